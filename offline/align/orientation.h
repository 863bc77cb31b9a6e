#pragma once
// Which way a mesh's faces face. Downloaded and generated models are often assembled from parts
// wound either way; morphing pairs surfaces by their normals (the inner wall of a cup with the
// inner wall of the other, not with its outer wall), so the normals must point out of the solid.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "common/mesh.h"

namespace protofind {

// The connected parts of the mesh (faces sharing a vertex), as a part index per face, and the
// number of parts.
std::vector<std::uint32_t> ConnectedParts(const Mesh& mesh, std::size_t* parts);

// Per face, +1 or -1: the sign that turns its normal (by its winding) out of the solid. Decided
// per connected part, by a vote of ray parity (a ray leaving a closed surface outward crosses it
// an even number of times), so that a part wound inside out is -1 throughout. Deterministic;
// parts that are not closed are judged by the same vote.
std::vector<std::int8_t> OutwardSigns(const Mesh& mesh);

// Unit area-weighted vertex normals (zero for a vertex without area), each face's normal taken
// with its sign when `signs` is given.
std::vector<Eigen::Vector3d> VertexNormals(const Mesh& mesh, const std::vector<std::int8_t>* signs = nullptr);

// The unit normal of a face (zero for a degenerate face).
Eigen::Vector3d FaceNormal(const Mesh& mesh, std::size_t face);

}  // namespace protofind
