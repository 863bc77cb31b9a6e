#pragma once
// Points on a mesh surface drawn in proportion to face area (so that a large flat face weighs as
// much as many small curved ones), the basis of D2 (Osada et al. 2002) and of the volumetric ICP.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/mesh.h"
#include "common/random.h"

namespace protofind {

class SurfaceSampler {
 public:
  // InputError via ValidateMesh when the mesh has no area.
  explicit SurfaceSampler(const Mesh& mesh);
  // One point, uniform over the surface area.
  Eigen::Vector3d Sample(Rng& rng) const;
  // `count` points; the same seed gives the same points. With `faces`, also the face each point
  // lies on (the points are the same either way).
  std::vector<Eigen::Vector3d> Sample(std::size_t count, std::uint64_t seed, std::vector<std::uint32_t>* faces = nullptr) const;
  double area() const { return total_area_; }

 private:
  Eigen::Vector3d Sample(Rng& rng, std::uint32_t* face) const;
  const Mesh& mesh_;
  std::vector<double> cumulative_;  // cumulative face areas
  double total_area_ = 0.0;
};

}  // namespace protofind
