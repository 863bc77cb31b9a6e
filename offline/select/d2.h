#pragma once
// D2 shape distribution (Osada, Funkhouser, Chazelle, Dobkin: "Shape distributions", ACM TOG
// 2002): the histogram of distances between random pairs of surface points, points drawn in
// proportion to face area. Distances are divided by their mean, so the histogram does not
// depend on the model's scale (nor, being built from distances, on its pose).
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace protofind {

struct D2Options {
  int bins = 64;                 // histogram bins, [8, 1024]
  std::size_t pairs = 1u << 17;  // point pairs drawn, [1000, 1e8]
  double range = 3.0;            // histogram covers [0, range * mean distance]; the rest lands in the last bin
  std::uint64_t seed = 1;        // sampling seed
  void Check() const;            // UsageError naming the field
  nlohmann::json ToJson() const;
};

struct D2Histogram {
  std::vector<double> pdf;        // bins summing to 1
  double mean_distance_m = 0.0;   // mean pair distance (the scale divided out)
  // Middle of the most frequent bin, in metres, found on a smoothed histogram so that sampling
  // noise does not move it (the scale estimate of the alignment stage).
  double mode_distance_m = 0.0;
};

// InputError when the mesh has no area.
D2Histogram ComputeD2(const Mesh& mesh, const D2Options& options = {});
// The same from pairs of points drawn (uniformly, with replacement) from an already
// area-weighted point sample. InputError when fewer than two points or all coincide.
D2Histogram ComputeD2(const std::vector<Eigen::Vector3d>& points, const D2Options& options = {});

}  // namespace protofind
