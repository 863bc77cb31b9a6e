#pragma once
// align-models and morph-models: the alignment and morphing stage as commands.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "formats/mesh_io.h"
#include "offline/align/alignment.h"
#include "offline/align/morph.h"

namespace protofind {

struct AlignModelsOptions {
  std::filesystem::path source, target;
  MeshLoadOptions source_load, target_load;
  std::filesystem::path json;  // optional report
  AlignOptions align;
  int threads = 0;             // 0: all cores
  void Check() const;
};

// Returns the report (what is printed and written).
nlohmann::json AlignModels(const AlignModelsOptions& options, const std::string& command_line);

struct MorphModelsOptions {
  std::filesystem::path selection;  // selection.json of select-models
  std::filesystem::path out;        // folder: manifest.json and models/
  std::string pairs = "all";        // "all" inlier pairs, or ranks "1-5,2-7" (source-destination)
  std::string format = "ply";       // ply or obj
  std::filesystem::path picture;    // side-by-side of source, morphs and destination; optional
  AlignOptions align;
  MorphOptions morph;
  int threads = 0;
  void Check() const;
};

struct MorphModelsSummary {
  std::size_t pairs = 0, morphs = 0;
  double seconds = 0;
  std::filesystem::path manifest;
};

MorphModelsSummary MorphModels(const MorphModelsOptions& options, const std::string& command_line);

}  // namespace protofind
