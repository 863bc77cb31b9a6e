#pragma once
// The contact sheet of a selection: one row per cluster, the inlier cluster first, each model as
// a shaded thumbnail with its name (like Figs. 3 and 4 of Klank et al. 2009).
#include <filesystem>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace protofind {

struct SheetEntry {
  const Mesh* mesh;
  std::string name;
  int cluster;
  bool inlier;
  double distance_to_centre;
};

// Writes a PNG (through a temporary name). OutputError naming the path on failure.
// `inlier_cluster` heads the sheet; members of other clusters that joined the inliers keep
// their cluster's row and get an inlier frame.
void WriteContactSheet(const std::filesystem::path& path, const std::vector<SheetEntry>& entries,
                       int inlier_cluster, const std::string& title);

}  // namespace protofind
