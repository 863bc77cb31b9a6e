#include "offline/align/orientation.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <numeric>

#include "offline/render/embree_scene.h"

namespace protofind {

std::vector<std::uint32_t> ConnectedParts(const Mesh& mesh, std::size_t* parts) {
  std::vector<std::uint32_t> root(mesh.vertices.size());
  std::iota(root.begin(), root.end(), 0u);
  auto find = [&](std::uint32_t v) {
    while (root[v] != v) v = root[v] = root[root[v]];
    return v;
  };
  for (const auto& f : mesh.faces) {
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t a = find(f[0]), b = find(f[std::size_t(k)]);
      if (a != b) root[std::max(a, b)] = std::min(a, b);
    }
  }
  std::vector<std::uint32_t> label(mesh.vertices.size(), ~0u), part(mesh.faces.size());
  std::uint32_t count = 0;
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const std::uint32_t r = find(mesh.faces[i][0]);
    if (label[r] == ~0u) label[r] = count++;
    part[i] = label[r];
  }
  if (parts) *parts = count;
  return part;
}

Eigen::Vector3d FaceNormal(const Mesh& mesh, std::size_t face) {
  const auto& f = mesh.faces[face];
  const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

std::vector<Eigen::Vector3d> VertexNormals(const Mesh& mesh, const std::vector<std::int8_t>* signs) {
  std::vector<Eigen::Vector3d> n(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const auto& f = mesh.faces[i];
    // The cross product's length is twice the area: area weighting for free.
    Eigen::Vector3d c = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    if (signs) c *= double((*signs)[i]);
    for (auto v : f) n[v] += c;
  }
  for (auto& v : n) {
    const double len = v.norm();
    v = len > 0 ? Eigen::Vector3d(v / len) : Eigen::Vector3d::Zero();
  }
  return n;
}

std::vector<std::int8_t> OutwardSigns(const Mesh& mesh) {
  std::size_t parts = 0;
  const std::vector<std::uint32_t> part = ConnectedParts(mesh, &parts);
  if (parts == 0) return {};
  EmbreeScene scene;
  scene.Add(mesh, 0);
  scene.Commit();
  const double size = BoundingBox(mesh).size().norm();
  // Up to 64 faces per part, spread over its face list, each voting with its area and three
  // rays (along the normal and tilted 25 degrees two ways), so that a ray grazing an edge or
  // slipping through a crack does not decide alone.
  std::vector<std::vector<std::uint32_t>> faces_of(parts);
  for (std::size_t i = 0; i < part.size(); ++i) faces_of[part[i]].push_back(std::uint32_t(i));
  std::vector<std::uint32_t> voters;
  for (const auto& list : faces_of) {
    const std::size_t n = std::min<std::size_t>(64, list.size());
    for (std::size_t k = 0; k < n; ++k) voters.push_back(list[k * list.size() / n]);
  }
  std::vector<double> inward(voters.size(), 0.0), weight(voters.size(), 0.0);
  tbb::parallel_for(std::size_t(0), voters.size(), [&](std::size_t i) {
    const std::size_t f = voters[i];
    const Eigen::Vector3d n = FaceNormal(mesh, f);
    if (n.isZero()) return;
    const auto& tri = mesh.faces[f];
    const Eigen::Vector3d centre = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
    const Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    int odd = 0;
    for (const Eigen::Vector3d& dir : {n, Eigen::Vector3d(n + 0.47 * t1), Eigen::Vector3d(n - 0.3 * t1 + 0.36 * t2)}) {
      const Eigen::Vector3d d = dir.normalized();
      const Eigen::Vector3d origin = centre + 1e-6 * size * d;
      int crossings = 0;
      float t = 0.f;
      for (; crossings < 1000; ++crossings) {
        const PrimaryHit hit = CastRay(scene.scene(), &context, origin, d, t);
        if (!hit.hit) break;
        t = hit.distance + float(1e-6 * size);
      }
      odd += crossings % 2;
    }
    weight[i] = FaceArea(mesh, f);
    inward[i] = odd >= 2 ? weight[i] : 0.0;
  });
  std::vector<double> part_inward(parts, 0.0), part_weight(parts, 0.0);
  for (std::size_t i = 0; i < voters.size(); ++i) {  // in order: the same sums for any thread count
    part_inward[part[voters[i]]] += inward[i];
    part_weight[part[voters[i]]] += weight[i];
  }
  std::vector<std::int8_t> signs(mesh.faces.size());
  for (std::size_t i = 0; i < signs.size(); ++i) signs[i] = part_inward[part[i]] > 0.5 * part_weight[part[i]] ? -1 : 1;
  return signs;
}

}  // namespace protofind
