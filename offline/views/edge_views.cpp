#include "offline/views/edge_views.h"

#include "offline/render/embree_scene.h"

#include <algorithm>
#include <array>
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

// What a view needs of an edge, side by side in memory: its end points and the third vertex of
// each face (for the silhouette test).
struct EdgeGeometry {
  Eigen::Vector3d a, b, o1, o2;
  Eigen::Vector3d n1, n2;  // outward normals of the faces, where `closed`
  bool crease;
  bool closed;  // the edge's surface is closed and consistently oriented: back faces are hidden
};

// Vertices at exactly the same place become one, so that texture seams (split vertices) do not
// read as boundary edges; faces that collapse are dropped.
Mesh Weld(const Mesh& in) {
  Mesh out;
  std::map<std::array<double, 3>, std::uint32_t> index;
  std::vector<std::uint32_t> remap(in.vertices.size());
  for (std::size_t i = 0; i < in.vertices.size(); ++i) {
    const auto& v = in.vertices[i];
    auto [it, inserted] = index.try_emplace({v.x(), v.y(), v.z()}, std::uint32_t(out.vertices.size()));
    if (inserted) out.vertices.push_back(v);
    remap[i] = it->second;
  }
  for (const auto& f : in.faces) {
    const std::array<std::uint32_t, 3> g = {remap[f[0]], remap[f[1]], remap[f[2]]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) out.faces.push_back(g);
  }
  return out;
}

// A point is hidden when the ray from the eye meets a surface clearly before it.
constexpr double kRelativeSlack = 1e-4;

}  // namespace

struct EdgeViewRenderer::Impl {
  Mesh mesh;
  EdgeViewOptions options;
  std::vector<Edge> edges;
  std::vector<EdgeGeometry> geometry;  // one per edge
  EmbreeScene embree;
  RTCScene scene = nullptr;
  double slack_m = 0;
  double crease_deg = 0;  // the one used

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
  m.mesh = Weld(mesh);
  m.options = options;
  m.slack_m = 1e-6 * BoundingBox(mesh).size().norm();

  // Edges with their faces. Faces are compared by their planes, not their winding, since models
  // from the internet are rarely consistently oriented.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> index;
  std::vector<int> uses;
  const Mesh& welded = m.mesh;
  for (std::size_t f = 0; f < welded.faces.size(); ++f) {
    if (FaceArea(welded, f) <= 0) continue;
    for (int k = 0; k < 3; ++k) {
      auto key = std::minmax(welded.faces[f][std::size_t(k)], welded.faces[f][std::size_t((k + 1) % 3)]);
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
  // An edge of exactly two faces; boundary and non-manifold edges are always edges.
  auto two_face = [&](std::size_t i) { return m.edges[i].f2 >= 0 && uses[i] == 2; };
  // Each two-face edge's unfold (1 where the faces continue flat, -1 where they fold back) and
  // its bend in degrees, with its length, for the facet test.
  std::vector<double> unfolds(m.edges.size()), bend_two_face, length_two_face;
  for (std::size_t i = 0; i < m.edges.size(); ++i) {
    if (!two_face(i)) continue;
    const Edge& e = m.edges[i];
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
    unfolds[i] = unfold;
    bend_two_face.push_back(std::acos(std::clamp(unfold, -1.0, 1.0)) * 180.0 / M_PI);
    length_two_face.push_back((m.mesh.vertices[e.b] - a).norm());
  }
  m.crease_deg = options.skip_facets ? FacetAwareCreaseDeg(bend_two_face, length_two_face, options.crease_deg) : options.crease_deg;
  const double cos_crease = std::cos(m.crease_deg * M_PI / 180.0);
  for (std::size_t i = 0; i < m.edges.size(); ++i) m.edges[i].crease = !two_face(i) || unfolds[i] < cos_crease;

  // Orientation: faces joined by two-face edges form components; a component whose every edge
  // has two faces and whose faces can be wound consistently is a closed surface, oriented
  // outward by its signed volume. The eye outside, such a surface hides its back faces.
  const std::size_t nf = welded.faces.size();
  std::vector<std::vector<std::size_t>> face_edges(nf);
  for (std::size_t i = 0; i < m.edges.size(); ++i) {
    face_edges[std::size_t(m.edges[i].f1)].push_back(i);
    if (m.edges[i].f2 >= 0) face_edges[std::size_t(m.edges[i].f2)].push_back(i);
  }
  // +1 when the face runs a -> b, -1 when b -> a.
  auto runs = [&](std::int64_t f, const Edge& e) {
    const auto& t = welded.faces[std::size_t(f)];
    for (int k = 0; k < 3; ++k) {
      if (t[std::size_t(k)] == e.a && t[std::size_t((k + 1) % 3)] == e.b) return 1;
    }
    return -1;
  };
  std::vector<int> flip(nf, 0);  // +1 keep, -1 reverse, 0 not reached
  std::vector<int> component(nf, -1);
  std::vector<char> component_closed;
  for (std::size_t seed = 0; seed < nf; ++seed) {
    if (component[seed] >= 0 || face_edges[seed].empty()) continue;
    const int c = int(component_closed.size());
    bool closed = true;
    std::vector<std::size_t> members = {seed}, stack = {seed};
    component[seed] = c;
    flip[seed] = 1;
    while (!stack.empty()) {
      const std::size_t f = stack.back();
      stack.pop_back();
      for (std::size_t ei : face_edges[f]) {
        const Edge& e = m.edges[ei];
        if (!two_face(ei)) {
          closed = false;
          continue;
        }
        const std::size_t g = std::size_t(e.f1) == f ? std::size_t(e.f2) : std::size_t(e.f1);
        // Consistent winding runs a shared edge in opposite directions.
        const int want = -flip[f] * runs(std::int64_t(f), e) * runs(std::int64_t(g), e);
        if (component[g] < 0) {
          component[g] = c;
          flip[g] = want;
          members.push_back(g);
          stack.push_back(g);
        } else if (flip[g] != want) {
          closed = false;  // not orientable (or two sheets share an edge)
        }
      }
    }
    if (closed) {
      double volume = 0;
      for (std::size_t f : members) {
        const auto& t = welded.faces[f];
        const Eigen::Vector3d& p0 = welded.vertices[t[0]];
        const Eigen::Vector3d& p1 = welded.vertices[t[1]];
        const Eigen::Vector3d& p2 = welded.vertices[t[2]];
        volume += flip[f] * p0.dot(p1.cross(p2));
      }
      if (volume < 0) {
        for (std::size_t f : members) flip[f] = -flip[f];
      }
      closed = volume != 0;
    }
    component_closed.push_back(closed);
  }
  auto outward = [&](std::int64_t f) {
    const auto& t = welded.faces[std::size_t(f)];
    const Eigen::Vector3d n = (welded.vertices[t[1]] - welded.vertices[t[0]]).cross(welded.vertices[t[2]] - welded.vertices[t[0]]);
    return Eigen::Vector3d(flip[std::size_t(f)] * n);
  };
  for (const Edge& e : m.edges) {
    const auto& v = m.mesh.vertices;
    EdgeGeometry g{v[e.a], v[e.b], v[m.Opposite(e.f1, e)], e.f2 >= 0 ? v[m.Opposite(e.f2, e)] : v[e.a],
                   Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), e.crease, false};
    if (options.cull_back_faces && e.f2 >= 0 && component_closed[std::size_t(component[std::size_t(e.f1)])]) {
      g.closed = true;
      g.n1 = outward(e.f1);
      g.n2 = outward(e.f2);
    }
    m.geometry.push_back(g);
  }

  m.embree.Add(mesh, 0);
  m.embree.Commit();
  m.scene = m.embree.scene();
}

EdgeViewRenderer::~EdgeViewRenderer() = default;

double EdgeViewRenderer::crease_deg() const { return impl_->crease_deg; }

double FacetAwareCreaseDeg(const std::vector<double>& bend_deg, const std::vector<double>& length, double base_deg) {
  // Edge length per whole degree of bend.
  std::array<double, 181> per_degree{};
  double total = 0;
  for (std::size_t i = 0; i < bend_deg.size(); ++i) {
    per_degree[std::size_t(std::clamp(int(bend_deg[i]), 0, 180))] += length[i];
    total += length[i];
  }
  if (!(total > 0)) return base_deg;
  auto share = [&](int lo, int hi) {  // of [lo, hi) degrees
    double s = 0;
    for (int d = std::max(0, lo); d < std::min(181, hi); ++d) s += per_degree[std::size_t(d)];
    return s / total;
  };
  constexpr double kMaxDeg = 50;  // facets bend less; a hexagonal prism's 60-degree edges are real
  double best = 0, crease = base_deg;
  // Bands that reach above the base angle (those wholly under it are no creases anyway).
  for (int b = std::max(0, int(std::floor(base_deg)) - 9); b + 12 <= kMaxDeg; ++b) {
    const double band = share(b, b + 10);
    if (band >= 0.10 && band >= 4 * share(b - 10, b) && band >= 4 * share(b + 10, b + 20) && band > best) {
      best = band;
      crease = std::max(base_deg, double(b + 12));
    }
  }
  return crease;
}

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
    *px = k.Project(c);
    return true;
  };
  std::vector<EdgeFeature> out;
  for (const EdgeGeometry& e : m.geometry) {
    const Eigen::Vector3d& a = e.a;
    const Eigen::Vector3d& b = e.b;
    bool silhouette = false;
    // Both faces turned away on a closed surface: hidden, no ray needed.
    if (e.closed && e.n1.dot(eye - a) <= 0 && e.n2.dot(eye - a) <= 0) continue;
    if (!e.crease) {
      // A contour: both faces lie on the same side of the plane through the edge and the eye.
      const Eigen::Vector3d plane = (a - eye).cross(b - eye);
      const double s1 = plane.dot(e.o1 - eye);
      const double s2 = plane.dot(e.o2 - eye);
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
    // Grouping by pixel in linear time: a per-thread image of list heads, of which only the
    // touched pixels are reset afterwards.
    thread_local std::vector<std::int32_t> head, tail;
    const std::size_t pixels = std::size_t(k.width) * std::size_t(k.height);
    if (head.size() < pixels) {
      head.assign(pixels, -1);
      tail.assign(pixels, -1);
    }
    std::vector<std::int32_t> next(out.size(), -1);
    std::vector<std::size_t> touched;  // pixels in the order of their first candidate
    for (std::size_t i = 0; i < out.size(); ++i) {
      const std::size_t pixel = std::size_t(int(out[i].pixel.y())) * std::size_t(k.width) + std::size_t(int(out[i].pixel.x()));
      if (head[pixel] < 0) {
        head[pixel] = std::int32_t(i);
        touched.push_back(pixel);
      } else {
        next[std::size_t(tail[pixel])] = std::int32_t(i);
      }
      tail[pixel] = std::int32_t(i);
    }
    order.reserve(out.size());
    for (std::size_t pixel : touched) {
      cursor.push_back(order.size());
      for (std::int32_t i = head[pixel]; i >= 0; i = next[std::size_t(i)]) order.push_back(std::size_t(i));
      group_end.push_back(order.size());
      head[pixel] = tail[pixel] = -1;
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
      const PrimaryHit hit = CastRay(impl_->scene, &ctx, eye, dir);
      if (!hit.hit) continue;
      const Eigen::Vector3d& n = hit.normal;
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
