#include "offline/align/alignment.h"

#include <tbb/parallel_for.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "common/error.h"
#include "common/sampling.h"
#include "offline/align/cube_rotations.h"
#include "offline/align/kdtree.h"
#include "offline/select/d2.h"

namespace protofind {

void AlignOptions::Check() const {
  if (samples < 100 || samples > 10'000'000) throw UsageError("samples: " + std::to_string(samples) + " is outside [100, 1e7]");
  if (coarse_samples < 50 || coarse_samples > samples) throw UsageError("coarse_samples: must be in [50, samples]");
  if (coarse_iterations < 1) throw UsageError("coarse_iterations: must be >= 1");
  if (refine_starts < 1 || refine_starts > 24) throw UsageError("refine_starts: " + std::to_string(refine_starts) + " is outside [1, 24]");
  if (max_iterations < 1) throw UsageError("max_iterations: must be >= 1");
  if (!(tolerance >= 0.0)) throw UsageError("tolerance: must be >= 0");
  if (!(trim >= 0.0 && trim <= 0.5)) throw UsageError("trim: " + std::to_string(trim) + " is outside [0, 0.5]");
  if (!(overlap_ratio > 0.0)) throw UsageError("overlap_ratio: must be > 0");
  if (!(max_scale_change >= 1.0 && max_scale_change <= 10.0)) throw UsageError("max_scale_change: must be in [1, 10]");
}

nlohmann::json AlignOptions::ToJson() const {
  return {{"samples", samples}, {"coarse_samples", coarse_samples}, {"coarse_iterations", coarse_iterations},
          {"refine_starts", refine_starts}, {"max_iterations", max_iterations}, {"tolerance", tolerance},
          {"estimate_scale", estimate_scale}, {"trim", trim}, {"max_scale_change", max_scale_change}, {"overlap_ratio", overlap_ratio}, {"seed", seed}};
}

Eigen::Affine3d AlignmentResult::target_from_source() const {
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.linear() = scale * rotation;
  t.translation() = translation;
  return t;
}

nlohmann::json AlignmentResult::ToJson() const {
  nlohmann::json r = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) r.push_back({rotation(i, 0), rotation(i, 1), rotation(i, 2)});
  return {{"rotation", r},
          {"translation_m", {translation.x(), translation.y(), translation.z()}},
          {"scale", scale},
          {"initial_scale", initial_scale},
          {"start", start},
          {"iterations", iterations},
          {"mean_distance_m", mean_distance_m},
          {"rms_distance_m", rms_distance_m},
          {"summed_distance_m", summed_distance_m},
          {"overlap", overlap},
          {"reverse_mean_distance_m", reverse_mean_distance_m},
          {"symmetric_distance_m", symmetric_distance_m},
          {"target_diameter_m", target_diameter_m}};
}

namespace {

struct Pose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
};

struct IcpRun {
  Pose pose;
  double mean = std::numeric_limits<double>::infinity();
  int iterations = 0;
};

// Closest target point of each transformed source point (first `count` points), in parallel;
// each result is written to its own slot, so the numbers do not depend on scheduling.
void Correspond(const std::vector<Eigen::Vector3d>& source, std::size_t count, const Pose& pose, const KdTree& tree,
                std::vector<std::uint32_t>* match, std::vector<double>* dist) {
  match->resize(count);
  dist->resize(count);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 256), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const KdTree::Hit h = tree.Nearest(pose.Apply(source[i]));
      (*match)[i] = h.index;
      (*dist)[i] = std::sqrt(h.squared_distance);
    }
  });
}

// The similarity (or rigid) transform that best maps source[i] onto target[match[i]] over the
// kept correspondences, i < match.size() (Umeyama 1991).
Pose FitPose(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
             const std::vector<std::uint32_t>& match, const std::vector<char>& keep, bool with_scale, double min_scale,
             double max_scale) {
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  double n = 0;
  for (std::size_t i = 0; i < match.size(); ++i) {
    if (!keep[i]) continue;
    ms += source[i];
    mt += target[match[i]];
    n += 1;
  }
  ms /= n;
  mt /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var_s = 0;
  for (std::size_t i = 0; i < match.size(); ++i) {
    if (!keep[i]) continue;
    const Eigen::Vector3d a = source[i] - ms;
    const Eigen::Vector3d b = target[match[i]] - mt;
    cov += b * a.transpose();
    var_s += a.squaredNorm();
  }
  cov /= n;
  var_s /= n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(1, 1, 1);
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d.z() = -1;
  Pose p;
  p.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  p.scale = with_scale && var_s > 0 ? std::clamp(svd.singularValues().dot(d) / var_s, min_scale, max_scale) : min_scale;
  p.translation = mt - p.scale * (p.rotation * ms);
  return p;
}

// Keeps all but the `trim` share of largest distances; ties keep the lower index.
std::vector<char> Keep(const std::vector<double>& dist, double trim) {
  std::vector<char> keep(dist.size(), 1);
  const auto drop = static_cast<std::size_t>(std::floor(trim * double(dist.size())));
  if (drop == 0) return keep;
  std::vector<std::size_t> order(dist.size());
  std::iota(order.begin(), order.end(), 0);
  std::nth_element(order.begin(), order.end() - std::ptrdiff_t(drop), order.end(), [&](std::size_t a, std::size_t b) {
    return dist[a] < dist[b] || (dist[a] == dist[b] && a < b);
  });
  for (auto it = order.end() - std::ptrdiff_t(drop); it != order.end(); ++it) keep[*it] = 0;
  return keep;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;  // sequential: the same sum for any thread count
  return v.empty() ? 0.0 : s / double(v.size());
}

IcpRun RunIcp(const std::vector<Eigen::Vector3d>& source, std::size_t count, const KdTree& tree, Pose pose,
              int iterations, double initial_scale, const AlignOptions& o) {
  // Rigid: the scale stays at the D2 estimate (min == max).
  const double lo = o.estimate_scale ? initial_scale / o.max_scale_change : initial_scale;
  const double hi = o.estimate_scale ? initial_scale * o.max_scale_change : initial_scale;
  std::vector<std::uint32_t> match;
  std::vector<double> dist;
  IcpRun run;
  double previous = std::numeric_limits<double>::infinity();
  for (int it = 0; it < iterations; ++it) {
    Correspond(source, count, pose, tree, &match, &dist);
    const double mean = Mean(dist);
    run.pose = pose;
    run.mean = mean;
    run.iterations = it;
    if (previous - mean < o.tolerance * previous) break;
    previous = mean;
    pose = FitPose(source, tree.points(), match, Keep(dist, o.trim), o.estimate_scale, lo, hi);
  }
  return run;
}

// Mean distance of the target points to their closest transformed source points.
double ReverseMean(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target, const Pose& pose) {
  std::vector<Eigen::Vector3d> moved(source.size());
  for (std::size_t i = 0; i < source.size(); ++i) moved[i] = pose.Apply(source[i]);
  const KdTree tree(std::move(moved));
  std::vector<double> d(target.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, target.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) d[i] = std::sqrt(tree.Nearest(target[i]).squared_distance);
  });
  return Mean(d);
}

Eigen::Vector3d Centroid(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p;
  return c / double(pts.size());
}

double Diameter(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d lo = pts.front(), hi = pts.front();
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

}  // namespace

AlignmentResult AlignPointSets(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
                               const AlignOptions& options) {
  options.Check();
  if (source.size() < 10 || target.size() < 10) throw InputError("alignment: each model needs at least 10 surface points");
  for (const auto* set : {&source, &target}) {
    for (const auto& p : *set) {
      if (!p.allFinite()) throw InputError("alignment: a surface point is not finite (NaN or inf)");
    }
  }
  const KdTree tree(target);
  D2Options d2;
  d2.seed = options.seed;
  d2.pairs = std::max<std::size_t>(20000, 4 * std::min(source.size(), target.size()));
  const double mode_s = ComputeD2(source, d2).mode_distance_m;
  const double mode_t = ComputeD2(target, d2).mode_distance_m;
  if (!(mode_s > 0) || !(mode_t > 0)) throw InputError("alignment: a model has no extent");
  const double s0 = mode_t / mode_s;
  const Eigen::Vector3d cs = Centroid(source), ct = Centroid(target);

  // Phase 1: every cube rotation, a few iterations on a subsample.
  const std::size_t coarse = std::min(options.coarse_samples, source.size());
  const auto& rotations = CubeRotations();
  std::vector<IcpRun> runs(rotations.size());
  for (std::size_t k = 0; k < rotations.size(); ++k) {
    Pose start;
    start.rotation = rotations[k];
    start.scale = s0;
    start.translation = ct - s0 * (rotations[k] * cs);
    runs[k] = RunIcp(source, coarse, tree, start, options.coarse_iterations, s0, options);
  }
  std::vector<std::size_t> order(runs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return runs[a].mean < runs[b].mean; });

  // Phase 2: the best starts at full density; the smallest distance, both ways, wins.
  AlignmentResult best;
  best.symmetric_distance_m = std::numeric_limits<double>::infinity();
  for (int r = 0; r < options.refine_starts; ++r) {
    const std::size_t k = order[std::size_t(r)];
    const IcpRun run = RunIcp(source, source.size(), tree, runs[k].pose, options.max_iterations, s0, options);
    const double reverse = ReverseMean(source, target, run.pose);
    const double symmetric = 0.5 * (run.mean + reverse);
    if (symmetric < best.symmetric_distance_m) {
      best.rotation = run.pose.rotation;
      best.translation = run.pose.translation;
      best.scale = run.pose.scale;
      best.start = int(k);
      best.iterations = run.iterations;
      best.symmetric_distance_m = symmetric;
      best.reverse_mean_distance_m = reverse;
    }
  }
  best.initial_scale = s0;
  best.target_diameter_m = Diameter(target);
  // Final figures for the winner.
  std::vector<std::uint32_t> match;
  std::vector<double> dist;
  Pose p;
  p.rotation = best.rotation;
  p.translation = best.translation;
  p.scale = best.scale;
  Correspond(source, source.size(), p, tree, &match, &dist);
  double sq = 0, sum = 0;
  std::size_t over = 0;
  const double near = options.overlap_ratio * best.target_diameter_m;
  for (double d : dist) {
    sum += d;
    sq += d * d;
    over += d <= near;
  }
  best.summed_distance_m = sum;
  best.mean_distance_m = sum / double(dist.size());
  best.rms_distance_m = std::sqrt(sq / double(dist.size()));
  best.overlap = double(over) / double(dist.size());
  return best;
}

AlignmentResult AlignMeshes(const Mesh& source, const Mesh& target, const AlignOptions& options) {
  options.Check();
  const SurfaceSampler ss(source), st(target);
  return AlignPointSets(ss.Sample(options.samples, options.seed), st.Sample(options.samples, options.seed + 1), options);
}

}  // namespace protofind
