#pragma once
// Exact distance from a point to a triangle mesh's surface (closest point on any triangle),
// through Embree's point queries. For measuring morphs and alignments without the bias that
// point-to-samples distances carry (their own sample spacing).
#include <Eigen/Core>
#include <memory>

#include "common/mesh.h"

namespace protofind {

class SurfaceDistance {
 public:
  explicit SurfaceDistance(const Mesh& mesh);  // InputError for an empty or degenerate mesh
  ~SurfaceDistance();
  SurfaceDistance(const SurfaceDistance&) = delete;
  SurfaceDistance& operator=(const SurfaceDistance&) = delete;
  // Thread-safe.
  double operator()(const Eigen::Vector3d& point) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The closest point of triangle (a, b, c) to p.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace protofind
