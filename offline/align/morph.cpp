#include "offline/align/morph.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <map>

#include "common/error.h"
#include "common/sampling.h"
#include "offline/align/kdtree.h"
#include "offline/align/orientation.h"
#include "offline/align/surface_distance.h"

namespace protofind {

void MorphOptions::Check() const {
  if (warp_steps < 1 || warp_steps > 100) throw UsageError("warp_steps: must be in [1, 100]");
  if (eps.empty()) throw UsageError("--eps: at least one value is needed");
  for (double e : eps) {
    if (!(e >= 0.0 && e <= 1.0)) throw UsageError("--eps: " + std::to_string(e) + " is outside [0, 1]");
  }
  if (!(normal_weight >= 0.0 && normal_weight < 1.0)) throw UsageError("normal_weight: must be in [0, 1)");
  if (destination_samples < 1000) throw UsageError("destination_samples: must be >= 1000");
  if (!(max_edge_ratio >= 0.0 && max_edge_ratio < 1.0)) throw UsageError("max_edge_ratio: must be in [0, 1)");
}

Mesh Subdivide(const Mesh& mesh) {
  Mesh out;
  out.vertices = mesh.vertices;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> midpoints;
  auto mid = [&](std::uint32_t a, std::uint32_t b) {
    const auto key = std::minmax(a, b);
    auto it = midpoints.find(key);
    if (it != midpoints.end()) return it->second;
    const auto id = static_cast<std::uint32_t>(out.vertices.size());
    out.vertices.push_back(0.5 * (mesh.vertices[a] + mesh.vertices[b]));
    midpoints.emplace(key, id);
    return id;
  };
  out.faces.reserve(mesh.faces.size() * 4);
  for (const auto& f : mesh.faces) {
    const std::uint32_t ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
    out.faces.push_back({f[0], ab, ca});
    out.faces.push_back({ab, f[1], bc});
    out.faces.push_back({ca, bc, f[2]});
    out.faces.push_back({ab, bc, ca});
  }
  return out;
}

namespace {

double LongestEdge(const Mesh& m) {
  double longest = 0;
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) longest = std::max(longest, (m.vertices[f[std::size_t(k)]] - m.vertices[f[std::size_t((k + 1) % 3)]]).norm());
  }
  return longest;
}

}  // namespace

std::vector<Morph> MorphMeshes(const Mesh& source, const Mesh& destination, const AlignmentResult& alignment,
                               const MorphOptions& options) {
  options.Check();
  ValidateMesh(source, "morph source");
  ValidateMesh(destination, "morph destination");
  Mesh aligned = source;
  for (auto& v : aligned.vertices) v = alignment.Apply(v);
  // Which way each face faces out; a subdivided face's four children face as it did.
  const bool oriented = options.normal_weight > 0;
  std::vector<std::int8_t> source_signs = oriented ? OutwardSigns(aligned) : std::vector<std::int8_t>(aligned.faces.size(), 1);
  const std::vector<std::int8_t> dst_signs = oriented ? OutwardSigns(destination) : std::vector<std::int8_t>(destination.faces.size(), 1);
  if (options.max_edge_ratio > 0) {
    const double limit = options.max_edge_ratio * BoundingBox(aligned).size().norm();
    while (LongestEdge(aligned) > limit && aligned.faces.size() * 4 <= options.max_faces) {
      aligned = Subdivide(aligned);
      std::vector<std::int8_t> children(4 * source_signs.size());
      for (std::size_t i = 0; i < children.size(); ++i) children[i] = source_signs[i / 4];
      source_signs = std::move(children);
    }
  }
  // Enough destination points that every vertex that owns some owns many: the mean of a few
  // random points would crumple the surface.
  const SurfaceSampler sampler(destination);
  std::vector<std::uint32_t> dst_faces;
  const std::vector<Eigen::Vector3d> dst = sampler.Sample(std::max(options.destination_samples, 16 * aligned.vertices.size()), options.seed, &dst_faces);
  // Points and their outward normals, scaled, side by side: the nearest in this space is near
  // and faces the same way.
  const double lambda = options.normal_weight * BoundingBox(destination).size().norm();
  auto joined = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    Vector6d x;
    x << p, lambda * n;
    return x;
  };
  std::vector<Vector6d> dst6(dst.size());
  for (std::size_t i = 0; i < dst.size(); ++i) dst6[i] = joined(dst[i], double(dst_signs[dst_faces[i]]) * FaceNormal(destination, dst_faces[i]));
  const KdTree6 tree(dst6);
  std::vector<std::vector<std::uint32_t>> neighbours(aligned.vertices.size());
  for (const auto& f : aligned.faces) {
    for (int k = 0; k < 3; ++k) {
      neighbours[f[std::size_t(k)]].push_back(f[std::size_t((k + 1) % 3)]);
      neighbours[f[std::size_t(k)]].push_back(f[std::size_t((k + 2) % 3)]);
    }
  }
  // The warp of the source onto the destination, found step by step (non-rigid ICP): each step
  // takes correspondences both ways from the current warp, smooths the displacements over the
  // mesh and moves the warp by them. Each destination point is paired with its closest warped
  // vertex; a vertex that is paired so goes toward the mean of its destination points, a vertex
  // that no destination point chose goes toward its own closest destination point. One-way
  // closest points leave the parts of the destination that no vertex lies closest to uncovered;
  // later steps let vertices slide on into them.
  std::vector<Eigen::Vector3d> warp = aligned.vertices;
  std::vector<Eigen::Vector3d> target(warp.size());
  std::vector<double> count(warp.size());
  std::vector<std::uint32_t> owner(dst.size());
  std::vector<Eigen::Vector3d> d(warp.size()), next(warp.size());
  Mesh warped = aligned;
  std::vector<Vector6d> warp6(warp.size());
  for (int step = 0; step < options.warp_steps; ++step) {
    warped.vertices = warp;
    const std::vector<Eigen::Vector3d> normals = VertexNormals(warped, &source_signs);
    for (std::size_t i = 0; i < warp.size(); ++i) warp6[i] = joined(warp[i], normals[i]);
    const KdTree6 vertices(warp6);
    tbb::parallel_for(std::size_t(0), dst.size(), [&](std::size_t i) { owner[i] = vertices.Nearest(dst6[i]).index; });
    std::fill(target.begin(), target.end(), Eigen::Vector3d::Zero());
    std::fill(count.begin(), count.end(), 0.0);
    for (std::size_t i = 0; i < dst.size(); ++i) {  // sequential: the same sums for any thread count
      target[owner[i]] += dst[i];
      count[owner[i]] += 1.0;
    }
    tbb::parallel_for(std::size_t(0), warp.size(), [&](std::size_t i) {
      const Eigen::Vector3d t = count[i] > 0 ? Eigen::Vector3d(target[i] / count[i]) : dst[tree.Nearest(warp6[i]).index];
      d[i] = t - warp[i];
    });
    // Correspondences of neighbouring vertices scatter (ownership of random points, thin
    // walls); averaging the displacement with the mesh neighbours keeps the surface from
    // crumpling while moving it as a whole.
    for (int round = 0; round < options.smoothing_rounds; ++round) {
      tbb::parallel_for(std::size_t(0), d.size(), [&](std::size_t i) {
        if (neighbours[i].empty()) {
          next[i] = d[i];
          return;
        }
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (auto j : neighbours[i]) mean += d[j];
        next[i] = 0.5 * d[i] + 0.5 * mean / double(neighbours[i].size());
      });
      std::swap(d, next);
    }
    for (std::size_t i = 0; i < warp.size(); ++i) warp[i] += d[i];
  }
  const std::vector<Eigen::Vector3d>& closest = warp;
  std::vector<Morph> out;
  for (double eps : options.eps) {
    Morph m;
    m.eps = eps;
    m.mesh = aligned;
    for (std::size_t i = 0; i < closest.size(); ++i) m.mesh.vertices[i] = eps * aligned.vertices[i] + (1.0 - eps) * closest[i];
    for (std::size_t f = 0; f < aligned.faces.size(); ++f) {
      const double before = FaceArea(aligned, f);
      if (before > 0 && FaceArea(m.mesh, f) < 1e-6 * before) m.collapsed_faces++;
    }
    for (const auto& v : m.mesh.vertices) {
      if (!v.allFinite()) throw Error(ExitCode::kInternal, "morph produced a non-finite vertex");
    }
    out.push_back(std::move(m));
  }
  return out;
}

double ChamferDistance(const Mesh& a, const Mesh& b, std::size_t samples, std::uint64_t seed) {
  const SurfaceSampler sa(a), sb(b);
  const auto qa = sa.Sample(samples, seed), qb = sb.Sample(samples, seed + 1);
  const SurfaceDistance to_a(a), to_b(b);
  std::vector<double> da(qa.size()), db(qb.size());
  tbb::parallel_for(std::size_t(0), qa.size(), [&](std::size_t i) { da[i] = to_b(qa[i]); });
  tbb::parallel_for(std::size_t(0), qb.size(), [&](std::size_t i) { db[i] = to_a(qb[i]); });
  double suma = 0, sumb = 0;
  for (double d : da) suma += d;
  for (double d : db) sumb += d;
  return 0.5 * (suma / double(da.size()) + sumb / double(db.size()));
}

}  // namespace protofind
