#include "offline/render/embree_scene.h"

#include <tbb/task_arena.h>

#include <limits>

#include "common/error.h"

namespace protofind {

EmbreeScene::EmbreeScene() {
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw Error(ExitCode::kInternal, "Embree: cannot create a device");
  scene_ = rtcNewScene(device_);
}

EmbreeScene::~EmbreeScene() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

void EmbreeScene::Add(const Mesh& mesh, unsigned id) {
  RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + std::size_t(k)] = float(mesh.vertices[i][k]);
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.faces.size()));
  for (std::size_t i = 0; i < mesh.faces.size(); ++i)
    for (int k = 0; k < 3; ++k) idx[3 * i + std::size_t(k)] = mesh.faces[i][std::size_t(k)];
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(scene_, geom, id);
  rtcReleaseGeometry(geom);
}

void EmbreeScene::Commit() {
  tbb::task_arena one_thread(1);
  one_thread.execute([&] { rtcCommitScene(scene_); });
}

PrimaryHit CastRay(RTCScene scene, RTCIntersectContext* context, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   float tnear) {
  RTCRayHit rh{};
  rh.ray.org_x = float(origin.x());
  rh.ray.org_y = float(origin.y());
  rh.ray.org_z = float(origin.z());
  rh.ray.dir_x = float(direction.x());
  rh.ray.dir_y = float(direction.y());
  rh.ray.dir_z = float(direction.z());
  rh.ray.tnear = tnear;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, context, &rh);
  PrimaryHit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.hit = true;
  h.geometry = rh.hit.geomID;
  h.primitive = rh.hit.primID;
  h.u = rh.hit.u;
  h.v = rh.hit.v;
  h.normal = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  h.distance = rh.ray.tfar;
  return h;
}

}  // namespace protofind
