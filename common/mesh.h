#pragma once
// The canonical triangle mesh every offline stage works on: Z up, metres.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace protofind {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;

  std::size_t num_faces() const { return faces.size(); }
  bool empty() const { return faces.empty(); }
};

struct AxisBox {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(0.0);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(0.0);
  Eigen::Vector3d size() const { return max - min; }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
};

double FaceArea(const Mesh& mesh, std::size_t face);
double SurfaceArea(const Mesh& mesh);
AxisBox BoundingBox(const Mesh& mesh);
// Applies x -> transform * x to every vertex.
void TransformMesh(const Eigen::Affine3d& transform, Mesh* mesh);
// Appends `other` (its faces re-indexed) to `mesh`.
void AppendMesh(const Mesh& other, Mesh* mesh);
// Throws InputError naming `what` when the mesh cannot be used: no faces, face indices out of
// range, non-finite vertices, or zero total area.
void ValidateMesh(const Mesh& mesh, const std::string& what);

}  // namespace protofind
