#include "offline/database/shapes.h"

#include <cmath>

namespace protofind::shapes {

Mesh Lathe(const std::vector<Eigen::Vector2d>& profile, int segments) {
  Mesh m;
  std::vector<std::vector<std::uint32_t>> rings;
  for (const auto& p : profile) {
    std::vector<std::uint32_t> ring;
    if (p.x() <= 1e-12) {
      ring.push_back(static_cast<std::uint32_t>(m.vertices.size()));
      m.vertices.emplace_back(0.0, 0.0, p.y());
    } else {
      for (int s = 0; s < segments; ++s) {
        const double a = 2.0 * M_PI * s / segments;
        ring.push_back(static_cast<std::uint32_t>(m.vertices.size()));
        m.vertices.emplace_back(p.x() * std::cos(a), p.x() * std::sin(a), p.y());
      }
    }
    rings.push_back(ring);
  }
  for (std::size_t i = 0; i + 1 < rings.size(); ++i) {
    const auto& a = rings[i];
    const auto& b = rings[i + 1];
    if (a.size() == 1 && b.size() == 1) continue;
    for (int s = 0; s < segments; ++s) {
      const int t = (s + 1) % segments;
      if (a.size() == 1) {
        m.faces.push_back({a[0], b[std::size_t(s)], b[std::size_t(t)]});
      } else if (b.size() == 1) {
        m.faces.push_back({a[std::size_t(s)], b[0], a[std::size_t(t)]});
      } else {
        m.faces.push_back({a[std::size_t(s)], b[std::size_t(s)], b[std::size_t(t)]});
        m.faces.push_back({a[std::size_t(s)], b[std::size_t(t)], a[std::size_t(t)]});
      }
    }
  }
  return m;
}

Mesh Tube(const std::vector<Eigen::Vector3d>& path, const std::vector<double>& radius, int sides, bool caps) {
  Mesh m;
  const std::size_t n = path.size();
  Eigen::Vector3d normal;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d t = (i + 1 < n ? path[i + 1] : path[i]) - (i > 0 ? path[i - 1] : path[i]);
    t.normalize();
    if (i == 0) {
      normal = t.unitOrthogonal();
    } else {
      normal = (normal - normal.dot(t) * t).normalized();  // parallel transport
    }
    const Eigen::Vector3d binormal = t.cross(normal);
    for (int s = 0; s < sides; ++s) {
      const double a = 2.0 * M_PI * s / sides;
      m.vertices.push_back(path[i] + radius[i] * (std::cos(a) * normal + std::sin(a) * binormal));
    }
  }
  auto idx = [sides](std::size_t ring, int s) { return static_cast<std::uint32_t>(ring * std::size_t(sides) + std::size_t(s % sides)); };
  for (std::size_t i = 0; i + 1 < n; ++i) {
    for (int s = 0; s < sides; ++s) {
      m.faces.push_back({idx(i, s), idx(i + 1, s), idx(i + 1, s + 1)});
      m.faces.push_back({idx(i, s), idx(i + 1, s + 1), idx(i, s + 1)});
    }
  }
  if (caps) {
    for (std::size_t end : {std::size_t(0), n - 1}) {
      const auto c = static_cast<std::uint32_t>(m.vertices.size());
      m.vertices.push_back(path[end]);
      for (int s = 0; s < sides; ++s) {
        if (end == 0) m.faces.push_back({c, idx(end, s + 1), idx(end, s)});
        else m.faces.push_back({c, idx(end, s), idx(end, s + 1)});
      }
    }
  }
  return m;
}

Mesh Tube(const std::vector<Eigen::Vector3d>& path, double radius, int sides, bool caps) {
  return Tube(path, std::vector<double>(path.size(), radius), sides, caps);
}

Mesh Box(const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  const Eigen::Vector3d h = 0.5 * size;
  return Extrude({{center.x() - h.x(), center.y() - h.y()},
                  {center.x() + h.x(), center.y() - h.y()},
                  {center.x() + h.x(), center.y() + h.y()},
                  {center.x() - h.x(), center.y() + h.y()}},
                 center.z() - h.z(), center.z() + h.z());
}

Mesh Extrude(const std::vector<Eigen::Vector2d>& outline, double z0, double z1) {
  Mesh m;
  const auto n = static_cast<std::uint32_t>(outline.size());
  for (const auto& p : outline) m.vertices.emplace_back(p.x(), p.y(), z0);
  for (const auto& p : outline) m.vertices.emplace_back(p.x(), p.y(), z1);
  for (std::uint32_t i = 1; i + 1 < n; ++i) {
    m.faces.push_back({0, i + 1, i});          // bottom, facing -z
    m.faces.push_back({n, n + i, n + i + 1});  // top, facing +z
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = (i + 1) % n;
    m.faces.push_back({i, j, n + j});
    m.faces.push_back({i, n + j, n + i});
  }
  return m;
}

Mesh Ellipsoid(const Eigen::Vector3d& center, double a, double b, double c, int segments, int rings) {
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i <= rings; ++i) {
    const double phi = M_PI * i / rings;
    profile.emplace_back(std::sin(phi), -std::cos(phi));
  }
  profile.front().x() = 0.0;
  profile.back().x() = 0.0;
  return Moved(Scaled(Lathe(profile, segments), {a, b, c}), center);
}

std::vector<Eigen::Vector3d> ArcXZ(double cx, double cz, double ax, double az, double from, double to, int steps) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= steps; ++i) {
    const double t = from + (to - from) * i / steps;
    pts.emplace_back(cx + ax * std::cos(t), 0.0, cz + az * std::sin(t));
  }
  return pts;
}

Mesh Moved(Mesh mesh, const Eigen::Vector3d& offset) {
  for (auto& v : mesh.vertices) v += offset;
  return mesh;
}

Mesh Rotated(Mesh mesh, double angle_z_rad) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle_z_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (auto& v : mesh.vertices) v = r * v;
  return mesh;
}

Mesh Scaled(Mesh mesh, const Eigen::Vector3d& factors) {
  for (auto& v : mesh.vertices) v = v.cwiseProduct(factors);
  return mesh;
}

void Add(Mesh* into, const Mesh& part) { AppendMesh(part, into); }

void StandOnPlane(Mesh* mesh) {
  const AxisBox box = BoundingBox(*mesh);
  const Eigen::Vector3d shift(-box.center().x(), -box.center().y(), -box.min.z());
  for (auto& v : mesh->vertices) v += shift;
}

}  // namespace protofind::shapes
