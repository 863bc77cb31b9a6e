#include "common/mesh.h"

#include <cmath>

#include "common/error.h"

namespace protofind {

double FaceArea(const Mesh& mesh, std::size_t face) {
  const auto& f = mesh.faces[face];
  const Eigen::Vector3d& a = mesh.vertices[f[0]];
  return 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
}

double SurfaceArea(const Mesh& mesh) {
  double area = 0.0;
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) area += FaceArea(mesh, i);
  return area;
}

AxisBox BoundingBox(const Mesh& mesh) {
  AxisBox box;
  if (mesh.vertices.empty()) return box;
  box.min = box.max = mesh.vertices.front();
  for (const auto& v : mesh.vertices) {
    box.min = box.min.cwiseMin(v);
    box.max = box.max.cwiseMax(v);
  }
  return box;
}

void TransformMesh(const Eigen::Affine3d& transform, Mesh* mesh) {
  for (auto& v : mesh->vertices) v = transform * v;
}

void AppendMesh(const Mesh& other, Mesh* mesh) {
  const auto offset = static_cast<std::uint32_t>(mesh->vertices.size());
  mesh->vertices.insert(mesh->vertices.end(), other.vertices.begin(), other.vertices.end());
  mesh->faces.reserve(mesh->faces.size() + other.faces.size());
  for (const auto& f : other.faces) mesh->faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
}

void ValidateMesh(const Mesh& mesh, const std::string& what) {
  if (mesh.faces.empty()) throw InputError(what + ": mesh has no triangles");
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw InputError(what + ": vertex " + std::to_string(i) + " is not finite (NaN or inf)");
    }
  }
  const std::size_t n = mesh.vertices.size();
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    for (auto idx : mesh.faces[i]) {
      if (idx >= n) {
        throw InputError(what + ": face " + std::to_string(i) + " names vertex " +
                         std::to_string(idx) + " but the mesh has " + std::to_string(n));
      }
    }
  }
  const double area = SurfaceArea(mesh);
  if (!(area > 0.0) || !std::isfinite(area)) {
    throw InputError(what + ": mesh has zero surface area (all triangles degenerate)");
  }
}

}  // namespace protofind
