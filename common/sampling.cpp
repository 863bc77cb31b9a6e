#include "common/sampling.h"

#include <algorithm>
#include <cmath>

namespace protofind {

SurfaceSampler::SurfaceSampler(const Mesh& mesh) : mesh_(mesh) {
  ValidateMesh(mesh, "surface sampling");
  cumulative_.resize(mesh.faces.size());
  double acc = 0.0;
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    acc += FaceArea(mesh, i);
    cumulative_[i] = acc;
  }
  total_area_ = acc;
}

Eigen::Vector3d SurfaceSampler::Sample(Rng& rng) const { return Sample(rng, nullptr); }

Eigen::Vector3d SurfaceSampler::Sample(Rng& rng, std::uint32_t* face) const {
  const double target = rng.Uniform() * total_area_;
  auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), target);
  if (it == cumulative_.end()) --it;
  const auto index = static_cast<std::uint32_t>(it - cumulative_.begin());
  if (face) *face = index;
  const auto& f = mesh_.faces[index];
  // Uniform in the triangle: the square-root warp of two uniforms.
  const double s = std::sqrt(rng.Uniform());
  const double t = rng.Uniform();
  const Eigen::Vector3d& a = mesh_.vertices[f[0]];
  const Eigen::Vector3d& b = mesh_.vertices[f[1]];
  const Eigen::Vector3d& c = mesh_.vertices[f[2]];
  return (1.0 - s) * a + s * (1.0 - t) * b + s * t * c;
}

std::vector<Eigen::Vector3d> SurfaceSampler::Sample(std::size_t count, std::uint64_t seed, std::vector<std::uint32_t>* faces) const {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> pts(count);
  if (faces) faces->resize(count);
  for (std::size_t i = 0; i < count; ++i) pts[i] = Sample(rng, faces ? &(*faces)[i] : nullptr);
  return pts;
}

}  // namespace protofind
