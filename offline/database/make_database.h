#pragma once
// make-database: a labelled kitchen model database laid out the way an internet database looks
// (a catalog of uploads with names, tags, licences, popularity; many formats, mixed units and up
// axes), whose searches return the three kinds of outliers of Klank et al. 2009 in realistic
// share. The truth (what each model really is) goes into truth.json, which the selector never
// reads.
#include <filesystem>
#include <string>

namespace protofind {

struct MakeDatabaseOptions {
  std::filesystem::path out;           // output folder
  std::uint64_t seed = 1;              // same seed, same database (byte for byte)
  int instances_per_class = 22;        // true instances per object class, >= 4
  int outliers_per_kind = 3;           // models per outlier kind and class (meaning, scene, similar)
  void Check() const;
};

struct MakeDatabaseSummary {
  std::size_t models = 0;
  std::size_t outliers = 0;
  std::size_t queries = 0;
  std::size_t min_faces = 0, max_faces = 0;
  double seconds = 0.0;
};

MakeDatabaseSummary MakeDatabase(const MakeDatabaseOptions& options, const std::string& command_line);

}  // namespace protofind
