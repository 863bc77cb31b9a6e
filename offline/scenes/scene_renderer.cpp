#include "offline/scenes/scene_renderer.h"

#include <tbb/parallel_for.h>

#include "offline/render/embree_scene.h"

#include <cmath>
#include <limits>

#include "common/error.h"

namespace protofind {

struct SceneRenderer::Impl {
  EmbreeScene embree;
  RTCScene scene = nullptr;
  std::vector<Mesh> world_meshes;  // per geometry id, in the world frame
  std::vector<Eigen::Isometry3d> object_from_world;  // per geometry id, for the textures
};

namespace {

// A hash of a lattice cell, in [0, 1): the seed of the procedural textures.
float CellNoise(int x, int y, int z) {
  std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return float(h & 0xffffffu) / float(0x1000000);
}

// Smoothly interpolated lattice noise, so that textures have gradients at several scales.
float ValueNoise(const Eigen::Vector3d& p) {
  const Eigen::Vector3d f = p.array().floor();
  const Eigen::Vector3d t = p - f;
  const int x = int(f.x()), y = int(f.y()), z = int(f.z());
  auto s = [](double u) { return u * u * (3 - 2 * u); };
  const double u = s(t.x()), v = s(t.y()), w = s(t.z());
  double r = 0;
  for (int dz = 0; dz <= 1; ++dz)
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        r += (dx ? u : 1 - u) * (dy ? v : 1 - v) * (dz ? w : 1 - w) * CellNoise(x + dx, y + dy, z + dz);
      }
  return float(r);
}

float Texture(const SceneObject& o, const Eigen::Vector3d& p_object) {
  const Eigen::Vector3d q = p_object / o.texture_scale_m;
  switch (o.texture) {
    case 1: {  // wood: stripes along x bent by noise
      const double v = std::sin(q.y() * 1.7 + 2.5 * ValueNoise(q * 0.3)) * 0.5 + 0.5;
      return float(0.82 + 0.18 * v);
    }
    case 2: {  // checker
      const int c = (int(std::floor(q.x())) + int(std::floor(q.y())) + int(std::floor(q.z()))) & 1;
      return c ? 1.0f : 0.55f;
    }
    default:
      return 0.75f + 0.25f * (0.6f * ValueNoise(q) + 0.4f * ValueNoise(q * 3.1));
  }
}

}  // namespace

SceneRenderer::SceneRenderer(std::vector<SceneObject> objects) : objects_(std::move(objects)), impl_(std::make_unique<Impl>()) {
  for (const SceneObject& o : objects_) {
    ValidateMesh(o.mesh, "scene object " + std::to_string(o.id));
    Mesh w = o.mesh;
    TransformMesh(Eigen::Affine3d(o.world_from_object.matrix()), &w);
    impl_->embree.Add(w, unsigned(impl_->world_meshes.size()));
    impl_->object_from_world.push_back(o.world_from_object.inverse());
    impl_->world_meshes.push_back(std::move(w));
  }
  impl_->embree.Commit();
  impl_->scene = impl_->embree.scene();
}

SceneRenderer::~SceneRenderer() = default;

RenderedImages SceneRenderer::Render(const Eigen::Isometry3d& camera_from_world, const CameraIntrinsics& k, const std::vector<Light>& lights,
                                     double ambient, bool shade) const {
  k.Check("render camera");
  RenderedImages out;
  out.colour = cv::Mat(k.height, k.width, CV_32FC3, cv::Scalar(0, 0, 0));
  out.depth = cv::Mat(k.height, k.width, CV_32F, cv::Scalar(0));
  out.ids = cv::Mat(k.height, k.width, CV_32S, cv::Scalar(-1));
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  const Eigen::Vector3d eye = world_from_camera.translation();
  const Eigen::Matrix3d rot = world_from_camera.linear();
  // A soft grey-blue background, brighter at the top, as behind a table in a room.
  tbb::parallel_for(0, k.height, [&](int y) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    for (int x = 0; x < k.width; ++x) {
      const Eigen::Vector3d ray_c((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d dir = (rot * ray_c).normalized();
      const PrimaryHit hit = CastRay(impl_->scene, &ctx, eye, dir);
      auto& c = out.colour.at<cv::Vec3f>(y, x);
      if (!hit.hit) {
        const float g = float(0.35 + 0.15 * (1.0 - double(y) / k.height));
        c = {g * 0.95f, g, g * 1.05f};  // BGR
        continue;
      }
      const SceneObject& o = objects_[hit.geometry];
      const Mesh& wm = impl_->world_meshes[hit.geometry];
      const auto& f = wm.faces[hit.primitive];
      const double u = hit.u, v = hit.v;
      // The hit point from the triangle (double precision), not from t along the ray.
      const Eigen::Vector3d p = (1 - u - v) * wm.vertices[f[0]] + u * wm.vertices[f[1]] + v * wm.vertices[f[2]];
      out.depth.at<float>(y, x) = float((camera_from_world * p).z());
      out.ids.at<int>(y, x) = o.id;
      if (!shade) continue;
      Eigen::Vector3d n = (wm.vertices[f[1]] - wm.vertices[f[0]]).cross(wm.vertices[f[2]] - wm.vertices[f[0]]).normalized();
      if (n.dot(dir) > 0) n = -n;  // face the camera: windings are not trusted
      double light = ambient;
      for (const Light& l : lights) {
        const Eigen::Vector3d ld = l.direction_to_light.normalized();
        const double lambert = n.dot(ld);
        if (lambert <= 0) continue;
        RTCRay shadow{};
        const Eigen::Vector3d origin = p + n * 1e-5;
        shadow.org_x = float(origin.x());
        shadow.org_y = float(origin.y());
        shadow.org_z = float(origin.z());
        shadow.dir_x = float(ld.x());
        shadow.dir_y = float(ld.y());
        shadow.dir_z = float(ld.z());
        shadow.tnear = 1e-5f;
        shadow.tfar = std::numeric_limits<float>::infinity();
        shadow.mask = 0xFFFFFFFFu;
        rtcOccluded1(impl_->scene, &ctx, &shadow);
        if (shadow.tfar >= 0.f) light += l.intensity * lambert;
      }
      const Eigen::Vector3d p_object = impl_->object_from_world[hit.geometry] * p;
      const float t = Texture(o, p_object);
      c = {float(o.albedo.z() * t * light), float(o.albedo.y() * t * light), float(o.albedo.x() * t * light)};
    }
  });
  return out;
}

}  // namespace protofind
