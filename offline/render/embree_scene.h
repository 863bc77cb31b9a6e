#pragma once
// The one place that builds Embree scenes of triangle meshes for the offline side (edge views,
// scene rendering, surface distances). The header is Embree's: include it only from .cpp files
// that use Embree themselves.
#include <embree3/rtcore.h>

#include <Eigen/Core>

#include "common/mesh.h"

namespace protofind {

class EmbreeScene {
 public:
  // The device is made without "threads=": with TBB, Embree turns that into a process-wide
  // tbb::global_control, which would hold every later parallel_for to that many threads.
  EmbreeScene();
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Adds a mesh (as float triangles) under geometry id `id`; before Commit only.
  void Add(const Mesh& mesh, unsigned id);
  // Builds the tree on one thread, so that it is the same whatever the thread count.
  void Commit();
  RTCScene scene() const { return scene_; }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

struct PrimaryHit {
  bool hit = false;
  unsigned geometry = 0, primitive = 0;
  float u = 0, v = 0;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // geometric, not normalised
  float distance = 0;                                // along the ray, in units of |direction|
};

// The first surface a ray meets beyond `tnear` (thread-safe; `context` per thread).
PrimaryHit CastRay(RTCScene scene, RTCIntersectContext* context, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   float tnear = 0.f);

}  // namespace protofind
