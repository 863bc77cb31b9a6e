#include "offline/select/d2.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/sampling.h"

namespace protofind {

void D2Options::Check() const {
  if (bins < 8 || bins > 1024) throw UsageError("bins: " + std::to_string(bins) + " is outside [8, 1024]");
  if (pairs < 1000 || pairs > 100'000'000) throw UsageError("pairs: " + std::to_string(pairs) + " is outside [1000, 1e8]");
  if (!(range >= 1.0 && range <= 10.0)) throw UsageError("range: " + std::to_string(range) + " is outside [1, 10]");
}

nlohmann::json D2Options::ToJson() const {
  return {{"bins", bins}, {"pairs", pairs}, {"d2_range", range}, {"seed", seed}};
}

namespace {

// Histogram, mean and smoothed mode of the distances of `pairs` pairs drawn by `draw`.
template <typename Draw>
D2Histogram D2FromPairs(const D2Options& options, Draw&& draw) {
  std::vector<float> distances(options.pairs);
  double sum = 0.0;
  for (auto& d : distances) {
    const Eigen::Vector3d a = draw();
    const Eigen::Vector3d b = draw();
    d = static_cast<float>((a - b).norm());
    sum += d;
  }
  D2Histogram h;
  h.mean_distance_m = sum / double(distances.size());
  if (!(h.mean_distance_m > 0.0)) throw InputError("D2: the shape collapses to a point");
  const double scale = options.bins / (options.range * h.mean_distance_m);
  std::vector<double> counts(std::size_t(options.bins), 0.0);
  for (float d : distances) {
    const int b = std::min(options.bins - 1, int(d * scale));
    counts[std::size_t(b)] += 1.0;
  }
  h.pdf.resize(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) h.pdf[i] = counts[i] / double(distances.size());

  // Mode on a [1 2 3 2 1]-smoothed histogram, so that it sits on the broad peak, not a noise spike.
  int best = 0;
  double best_v = -1.0;
  for (int i = 0; i < options.bins; ++i) {
    double v = 0.0;
    for (int k = -2; k <= 2; ++k) {
      const int j = std::clamp(i + k, 0, options.bins - 1);
      v += (3 - std::abs(k)) * h.pdf[std::size_t(j)];
    }
    if (v > best_v) {
      best_v = v;
      best = i;
    }
  }
  h.mode_distance_m = (best + 0.5) / scale;
  return h;
}

}  // namespace

D2Histogram ComputeD2(const Mesh& mesh, const D2Options& options) {
  options.Check();
  const SurfaceSampler sampler(mesh);
  Rng rng(options.seed);
  return D2FromPairs(options, [&] { return sampler.Sample(rng); });
}

D2Histogram ComputeD2(const std::vector<Eigen::Vector3d>& points, const D2Options& options) {
  options.Check();
  if (points.size() < 2) throw InputError("D2: needs at least two points");
  Rng rng(options.seed);
  return D2FromPairs(options, [&]() -> const Eigen::Vector3d& { return points[rng.Below(points.size())]; });
}

}  // namespace protofind
