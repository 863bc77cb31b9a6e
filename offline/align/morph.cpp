#include "offline/align/morph.h"

#include <tbb/parallel_for.h>

#include <cmath>

#include "common/error.h"
#include "common/sampling.h"
#include "offline/align/kdtree.h"

namespace protofind {

void MorphOptions::Check() const {
  if (eps.empty()) throw UsageError("--eps: at least one value is needed");
  for (double e : eps) {
    if (!(e >= 0.0 && e <= 1.0)) throw UsageError("--eps: " + std::to_string(e) + " is outside [0, 1]");
  }
  if (destination_samples < 1000) throw UsageError("destination_samples: must be >= 1000");
}

std::vector<Morph> MorphMeshes(const Mesh& source, const Mesh& destination, const AlignmentResult& alignment,
                               const MorphOptions& options) {
  options.Check();
  ValidateMesh(source, "morph source");
  ValidateMesh(destination, "morph destination");
  const SurfaceSampler sampler(destination);
  const KdTree tree(sampler.Sample(options.destination_samples, options.seed));
  Mesh aligned = source;
  for (auto& v : aligned.vertices) v = alignment.Apply(v);
  std::vector<Eigen::Vector3d> closest(aligned.vertices.size());
  tbb::parallel_for(std::size_t(0), aligned.vertices.size(), [&](std::size_t i) {
    closest[i] = tree.points()[tree.Nearest(aligned.vertices[i]).index];
  });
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
  const auto pa = SurfaceSampler(a).Sample(samples, seed);
  const auto pb = SurfaceSampler(b).Sample(samples, seed + 1);
  const KdTree ta(pa), tb(pb);
  std::vector<double> da(pa.size()), db(pb.size());
  tbb::parallel_for(std::size_t(0), pa.size(), [&](std::size_t i) { da[i] = std::sqrt(tb.Nearest(pa[i]).squared_distance); });
  tbb::parallel_for(std::size_t(0), pb.size(), [&](std::size_t i) { db[i] = std::sqrt(ta.Nearest(pb[i]).squared_distance); });
  double sa = 0, sb = 0;
  for (double d : da) sa += d;
  for (double d : db) sb += d;
  return 0.5 * (sa / double(da.size()) + sb / double(db.size()));
}

}  // namespace protofind
