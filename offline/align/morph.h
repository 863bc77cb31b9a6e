#pragma once
// Morphing between two aligned models (Klank et al. 2009, section III-C): each source point moves
// toward its correspondence on the destination, P = eps * P_src + (1 - eps) * P_dst. The result
// is the source mesh with its vertices moved, so that it renders like any downloaded model.
// The destination place of each vertex comes from a non-rigid warp of the source onto the
// destination (a few steps of smoothed two-way closest points, see MorphOptions::warp_steps): a
// vertex goes toward the mean of the destination points that chose it as their closest vertex,
// or, when none did, toward its own closest destination point, so that the morph also reaches
// the parts of the destination that no vertex lies closest to. "Closest" weighs which way the
// surfaces face (MorphOptions::normal_weight), so that thin walls pair side with side.
#include <vector>

#include "common/mesh.h"
#include "offline/align/alignment.h"

namespace protofind {

struct MorphOptions {
  std::vector<double> eps = {0.5};         // each in [0, 1]: 1 is the (aligned) source, 0 the destination
  std::size_t destination_samples = 100000;  // dense samples standing in for the destination's surface (at least 16 per vertex)
  // Before morphing, the source mesh is refined (each triangle split in four, the surface
  // unchanged) until no edge is longer than this share of its diameter, so that a coarse model
  // can follow the destination's shape; 0 keeps the source's own vertices.
  double max_edge_ratio = 0.03;
  std::size_t max_faces = 150000;  // refinement stops before exceeding this
  int smoothing_rounds = 2;        // rounds of averaging each vertex's displacement with its neighbours'
  int warp_steps = 6;              // steps of the non-rigid warp onto the destination (1: one-shot
                                   // closest points; more let vertices slide into uncovered parts)
  // Correspondences pair points that are near and face the same way: the distance is measured
  // with the outward normals, times this share of the destination's diameter, beside the
  // points (so that the inner wall of a cup pairs with the other's inner wall, not with its
  // outer wall 3 mm away), parts wound inside out taken as facing out (see OutwardSigns).
  // 0: nearest points only.
  double normal_weight = 0.01;
  std::uint64_t seed = 1;
  void Check() const;                      // UsageError naming the field
};

struct Morph {
  double eps = 0.5;
  Mesh mesh;                          // in the destination's frame, metres, Z up
  std::size_t collapsed_faces = 0;    // faces whose area fell under 1e-6 of their aligned area
};

// Splits every triangle into four at its edge midpoints (shared between neighbours): face i
// becomes faces 4i..4i+3, wound as it was.
Mesh Subdivide(const Mesh& mesh);

// One morph per eps. `alignment` maps source points into the destination's frame.
std::vector<Morph> MorphMeshes(const Mesh& source, const Mesh& destination, const AlignmentResult& alignment,
                               const MorphOptions& options = {});

// Symmetric Chamfer distance: the mean of both mean closest-point distances between the meshes,
// estimated from `samples` area-weighted points on each, each measured exactly to the other's
// surface (so that identical meshes score zero, whatever the sampling). Metres.
double ChamferDistance(const Mesh& a, const Mesh& b, std::size_t samples = 20000, std::uint64_t seed = 1);

}  // namespace protofind
