#include "offline/views/edge_views.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "common/error.h"

namespace protofind {

void EdgeViewOptions::Check() const {
  if (!(crease_deg >= 0 && crease_deg <= 180)) throw UsageError("crease_deg: must be in [0, 180]");
  if (!(sample_step_px > 0 && sample_step_px <= 100)) throw UsageError("sample_step_px: must be in (0, 100]");
}

namespace {

struct Edge {
  std::uint32_t a, b;       // vertices
  std::int64_t f1, f2;      // adjacent faces; f2 = -1 on a boundary
  bool crease = false;      // or boundary
};

// A point is hidden when the ray from the eye meets a surface clearly before it.
constexpr double kRelativeSlack = 1e-4;

}  // namespace

struct EdgeViewRenderer::Impl {
  Mesh mesh;
  EdgeViewOptions options;
  std::vector<Edge> edges;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  double slack_m = 0;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  std::uint32_t Opposite(std::int64_t face, const Edge& e) const {
    for (auto v : mesh.faces[std::size_t(face)]) {
      if (v != e.a && v != e.b) return v;
    }
    return mesh.faces[std::size_t(face)][0];
  }
};

EdgeViewRenderer::EdgeViewRenderer(const Mesh& mesh, const EdgeViewOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  ValidateMesh(mesh, "edge views");
  Impl& m = *impl_;
  m.mesh = mesh;
  m.options = options;
  m.slack_m = 1e-6 * BoundingBox(mesh).size().norm();

  // Edges with their faces. Faces are compared by their planes, not their winding, since models
  // from the internet are rarely consistently oriented.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> index;
  std::vector<int> uses;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (FaceArea(mesh, f) <= 0) continue;
    for (int k = 0; k < 3; ++k) {
      auto key = std::minmax(mesh.faces[f][std::size_t(k)], mesh.faces[f][std::size_t((k + 1) % 3)]);
      auto [it, inserted] = index.try_emplace(key, m.edges.size());
      if (inserted) {
        m.edges.push_back({key.first, key.second, std::int64_t(f), -1});
        uses.push_back(1);
      } else {
        if (uses[it->second] == 1) m.edges[it->second].f2 = std::int64_t(f);
        uses[it->second]++;
      }
    }
  }
  const double cos_crease = std::cos(options.crease_deg * M_PI / 180.0);
  for (std::size_t i = 0; i < m.edges.size(); ++i) {
    Edge& e = m.edges[i];
    if (e.f2 < 0 || uses[i] > 2) {
      e.crease = true;  // boundary or non-manifold: always an edge
      continue;
    }
    // The angle between the faces, orientation-free (winding is not trusted).
    const Eigen::Vector3d a = m.mesh.vertices[e.a];
    const Eigen::Vector3d edge_dir = (m.mesh.vertices[e.b] - a).normalized();
    const Eigen::Vector3d p1 = m.mesh.vertices[m.Opposite(e.f1, e)] - a;
    const Eigen::Vector3d p2 = m.mesh.vertices[m.Opposite(e.f2, e)] - a;
    // In-plane directions from the edge into each face; for a flat continuation they point in
    // opposite directions.
    const Eigen::Vector3d d1 = (p1 - p1.dot(edge_dir) * edge_dir).normalized();
    const Eigen::Vector3d d2 = (p2 - p2.dot(edge_dir) * edge_dir).normalized();
    const double unfold = -d1.dot(d2);  // 1 when flat, -1 when folded back onto itself
    e.crease = unfold < cos_crease;
  }

  m.device = rtcNewDevice("threads=1");
  if (!m.device) throw Error(ExitCode::kInternal, "Embree: cannot create a device");
  m.scene = rtcNewScene(m.device);
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) v[3 * i + std::size_t(k)] = float(mesh.vertices[i][k]);
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.faces.size()));
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) idx[3 * i + std::size_t(k)] = mesh.faces[i][std::size_t(k)];
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(m.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(m.scene);
}

EdgeViewRenderer::~EdgeViewRenderer() = default;

std::size_t EdgeViewRenderer::crease_edges() const {
  std::size_t n = 0;
  for (const auto& e : impl_->edges) n += e.crease;
  return n;
}

namespace {

// The shadow ray from the eye to a point: direction and the length up to which anything met
// hides the point (less a slack for the point's own faces). The packet and single paths build
// it the same way, so that they agree to the bit.
struct ShadowRay {
  float org[3], dir[3], tfar;
};

ShadowRay MakeRay(const Eigen::Vector3d& point, const Eigen::Vector3d& eye, double slack_m) {
  const Eigen::Vector3d d = point - eye;
  const double dist = d.norm();
  ShadowRay r{};
  const Eigen::Vector3d dir = dist > 0 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitZ();
  for (int k = 0; k < 3; ++k) {
    r.org[k] = float(eye[k]);
    r.dir[k] = float(dir[k]);
  }
  r.tfar = float(dist * (1.0 - kRelativeSlack) - slack_m);
  return r;
}

}  // namespace

bool EdgeViewRenderer::Visible(const Eigen::Vector3d& point, const Eigen::Vector3d& eye) const {
  const ShadowRay s = MakeRay(point, eye, impl_->slack_m);
  if (!(s.tfar > 0)) return true;
  RTCRay ray;
  ray.org_x = s.org[0];
  ray.org_y = s.org[1];
  ray.org_z = s.org[2];
  ray.dir_x = s.dir[0];
  ray.dir_y = s.dir[1];
  ray.dir_z = s.dir[2];
  ray.tnear = 0.f;
  ray.tfar = s.tfar;
  ray.mask = 0xFFFFFFFFu;
  ray.flags = 0;
  ray.time = 0.f;
  ray.id = 0;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcOccluded1(impl_->scene, &ctx, &ray);
  // rtcOccluded1 sets tfar to -inf when something is in the way.
  return ray.tfar >= 0.f;
}

std::vector<EdgeFeature> EdgeViewRenderer::Render(const Eigen::Isometry3d& camera_from_object, const CameraIntrinsics& k,
                                                  std::vector<EdgeFeature>* hidden) const {
  const Impl& m = *impl_;
  const Eigen::Isometry3d object_from_camera = camera_from_object.inverse();
  const Eigen::Vector3d eye = object_from_camera.translation();
  auto project = [&](const Eigen::Vector3d& p, Eigen::Vector2d* px) {
    const Eigen::Vector3d c = camera_from_object * p;
    if (c.z() <= 1e-9) return false;
    *px = {k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy};
    return true;
  };
  std::vector<EdgeFeature> out;
  for (const Edge& e : m.edges) {
    const Eigen::Vector3d a = m.mesh.vertices[e.a], b = m.mesh.vertices[e.b];
    bool silhouette = false;
    if (!e.crease) {
      // A contour: both faces lie on the same side of the plane through the edge and the eye.
      const Eigen::Vector3d plane = (a - eye).cross(b - eye);
      const double s1 = plane.dot(m.mesh.vertices[m.Opposite(e.f1, e)] - eye);
      const double s2 = plane.dot(m.mesh.vertices[m.Opposite(e.f2, e)] - eye);
      silhouette = s1 * s2 > 0;
      if (!silhouette) continue;
    }
    Eigen::Vector2d pa, pb;
    if (!project(a, &pa) || !project(b, &pb)) continue;
    const double length_px = (pb - pa).norm();
    if (length_px < 1e-6) continue;
    const Eigen::Vector2d along = (pb - pa) / length_px;
    double direction = std::atan2(along.x(), -along.y());  // the normal (-y, x) of the edge direction
    direction = std::fmod(direction + 2 * M_PI, M_PI);
    const int n = std::max(1, int(std::floor(length_px / m.options.sample_step_px)));
    for (int i = 0; i < n; ++i) {
      const double t = (i + 0.5) / n;  // centres, so that shared end points are not doubled
      // The sample at the same place in 3D (perspective: interpolate in 3D, then project).
      const Eigen::Vector3d p = (1 - t) * a + t * b;
      Eigen::Vector2d px;
      if (!project(p, &px)) continue;
      if (px.x() < 0 || px.y() < 0 || px.x() >= k.width || px.y() >= k.height) continue;
      out.push_back({px.cast<float>(), float(direction), p.cast<float>(), silhouette});
    }
  }
  // Hidden-part removal: keep the candidates the eye sees, in their order. With one_per_pixel,
  // each pixel keeps its first visible candidate: candidates are tested a round at a time (the
  // next untested one of every pixel still open), so that a pixel stops costing rays as soon as
  // it has its feature.
  std::vector<std::size_t> to_test;
  std::vector<char> visible(out.size(), 0);
  std::vector<std::size_t> order;       // candidates grouped by pixel, in their order inside a group
  std::vector<std::size_t> group_end;   // per group, one past its last entry in `order`
  std::vector<std::size_t> cursor;      // per open group, the next entry of `order` to test
  if (m.options.one_per_pixel) {
    order.resize(out.size());
    std::vector<std::uint64_t> key(out.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      order[i] = i;
      key[i] = std::uint64_t(int(out[i].pixel.y())) * std::uint64_t(k.width) + std::uint64_t(int(out[i].pixel.x()));
    }
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
    for (std::size_t i = 0; i < order.size(); ++i) {
      if (i + 1 == order.size() || key[order[i + 1]] != key[order[i]]) group_end.push_back(i + 1);
    }
    std::size_t start = 0;
    for (std::size_t g = 0; g < group_end.size(); ++g) {
      cursor.push_back(start);
      start = group_end[g];
    }
  }
  std::vector<std::size_t> open(cursor.size());
  for (std::size_t g = 0; g < open.size(); ++g) open[g] = g;
  auto test = [&](const std::vector<std::size_t>& which) {
    if (!m.options.ray_packets) {
      for (std::size_t i : which) visible[i] = Visible(out[i].point_m.cast<double>(), eye);
      return;
    }
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    for (std::size_t base = 0; base < which.size(); base += 16) {
      alignas(64) RTCRay16 rays;
      alignas(64) int valid[16];
      for (int j = 0; j < 16; ++j) {
        valid[j] = 0;
        if (base + std::size_t(j) >= which.size()) continue;
        const std::size_t i = which[base + std::size_t(j)];
        const ShadowRay s = MakeRay(out[i].point_m.cast<double>(), eye, m.slack_m);
        if (!(s.tfar > 0)) {  // at the eye: seen
          visible[i] = 1;
          continue;
        }
        valid[j] = -1;
        rays.org_x[j] = s.org[0];
        rays.org_y[j] = s.org[1];
        rays.org_z[j] = s.org[2];
        rays.dir_x[j] = s.dir[0];
        rays.dir_y[j] = s.dir[1];
        rays.dir_z[j] = s.dir[2];
        rays.tnear[j] = 0.f;
        rays.tfar[j] = s.tfar;
        rays.mask[j] = 0xFFFFFFFFu;
        rays.flags[j] = 0;
        rays.time[j] = 0.f;
        rays.id[j] = unsigned(j);
      }
      rtcOccluded16(valid, m.scene, &ctx, &rays);
      for (int j = 0; j < 16; ++j) {
        if (valid[j]) visible[which[base + std::size_t(j)]] = rays.tfar[j] >= 0.f;
      }
    }
  };
  std::vector<char> tested(out.size(), 0);
  if (!m.options.one_per_pixel) {
    to_test.resize(out.size());
    for (std::size_t i = 0; i < out.size(); ++i) to_test[i] = i;
    test(to_test);
    std::fill(tested.begin(), tested.end(), 1);
  } else {
    while (!open.empty()) {
      to_test.clear();
      for (std::size_t g : open) to_test.push_back(order[cursor[g]]);
      test(to_test);
      std::size_t still = 0;
      for (std::size_t g : open) {
        tested[order[cursor[g]]] = 1;
        if (visible[order[cursor[g]]]) continue;  // this pixel has its feature
        if (++cursor[g] < group_end[g]) open[still++] = g;
      }
      open.resize(still);
    }
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!tested[i]) continue;
    if (visible[i]) {
      out[kept++] = out[i];
    } else if (hidden) {
      hidden->push_back(out[i]);
    }
  }
  out.resize(kept);
  return out;
}

std::vector<float> EdgeViewRenderer::Shade(const Eigen::Isometry3d& camera_from_object, const CameraIntrinsics& k) const {
  k.Check("shade camera");
  const Eigen::Isometry3d object_from_camera = camera_from_object.inverse();
  const Eigen::Vector3d eye = object_from_camera.translation();
  std::vector<float> out(std::size_t(k.width) * std::size_t(k.height), -1.f);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x) {
      const Eigen::Vector3d dir = (object_from_camera.linear() * Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0)).normalized();
      RTCRayHit rh{};
      rh.ray.org_x = float(eye.x());
      rh.ray.org_y = float(eye.y());
      rh.ray.org_z = float(eye.z());
      rh.ray.dir_x = float(dir.x());
      rh.ray.dir_y = float(dir.y());
      rh.ray.dir_z = float(dir.z());
      rh.ray.tnear = 0.f;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.mask = 0xFFFFFFFFu;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(impl_->scene, &ctx, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      const Eigen::Vector3d n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
      out[std::size_t(y) * std::size_t(k.width) + std::size_t(x)] = float(std::abs(n.normalized().dot(dir)));
    }
  }
  return out;
}

bool VisibleBruteForce(const Mesh& mesh, const Eigen::Vector3d& point, const Eigen::Vector3d& eye) {
  const Eigen::Vector3d d = point - eye;
  const double dist = d.norm();
  const Eigen::Vector3d dir = d / dist;
  const double limit = dist * (1.0 - kRelativeSlack) - 1e-6 * BoundingBox(mesh).size().norm();
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d v0 = mesh.vertices[f[0]], e1 = mesh.vertices[f[1]] - v0, e2 = mesh.vertices[f[2]] - v0;
    const Eigen::Vector3d p = dir.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = eye - v0;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > 0 && t < limit) return false;
  }
  return true;
}

}  // namespace protofind
