#include "offline/select/kmeans.h"

#include <algorithm>
#include <limits>

#include "common/error.h"
#include "common/random.h"

namespace protofind {

void KMeansOptions::Check() const {
  if (k < 1 || k > 100) throw UsageError("k: " + std::to_string(k) + " is outside [1, 100]");
  if (restarts < 1 || restarts > 10000) throw UsageError("restarts: " + std::to_string(restarts) + " is outside [1, 10000]");
  if (max_iterations < 1) throw UsageError("max_iterations: must be >= 1");
}

namespace {

using Hist = std::vector<double>;

Hist Mean(const std::vector<Hist>& points, const std::vector<int>& assignment, int cluster) {
  Hist m(points.front().size(), 0.0);
  int n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (assignment[i] != cluster) continue;
    for (std::size_t b = 0; b < m.size(); ++b) m[b] += points[i][b];
    ++n;
  }
  if (n > 0) for (double& v : m) v /= n;
  return m;
}

// Renumbers clusters in order of their first member, so that equal partitions compare equal.
void Canonicalise(KMeansResult* r) {
  std::vector<int> map(r->centres.size(), -1);
  int next = 0;
  for (int& a : r->assignment) {
    if (map[std::size_t(a)] < 0) map[std::size_t(a)] = next++;
    a = map[std::size_t(a)];
  }
  std::vector<Hist> centres(static_cast<std::size_t>(next));
  for (std::size_t c = 0; c < map.size(); ++c) {
    if (map[c] >= 0) centres[std::size_t(map[c])] = r->centres[c];
  }
  r->centres = centres;
}

KMeansResult RunOnce(const std::vector<Hist>& points, int k, const KMeansOptions& o, Rng& rng) {
  const std::size_t n = points.size();
  // k-means++: each next centre drawn with probability proportional to its squared distance.
  std::vector<Hist> centres = {points[rng.Below(n)]};
  std::vector<double> d2(n);
  while (int(centres.size()) < k) {
    double total = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::max();
      for (const auto& c : centres) best = std::min(best, Distance(o.distance, points[i], c));
      d2[i] = best * best;
      total += d2[i];
    }
    if (total <= 0.0) break;  // fewer distinct points than k
    double target = rng.Uniform() * total;
    std::size_t pick = 0;
    for (; pick + 1 < n; ++pick) {
      target -= d2[pick];
      if (target < 0.0) break;
    }
    centres.push_back(points[pick]);
  }
  KMeansResult r;
  r.assignment.assign(n, -1);
  for (int it = 0; it < o.max_iterations; ++it) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      int best = 0;
      double best_d = std::numeric_limits<double>::max();
      for (std::size_t c = 0; c < centres.size(); ++c) {
        const double d = Distance(o.distance, points[i], centres[c]);
        if (d < best_d) {  // strict: ties go to the lower cluster
          best_d = d;
          best = int(c);
        }
      }
      if (r.assignment[i] != best) {
        r.assignment[i] = best;
        changed = true;
      }
    }
    for (std::size_t c = 0; c < centres.size(); ++c) {
      if (std::count(r.assignment.begin(), r.assignment.end(), int(c)) > 0) centres[c] = Mean(points, r.assignment, int(c));
    }
    if (!changed) break;
  }
  r.centres = centres;
  r.cost = 0.0;
  for (std::size_t i = 0; i < n; ++i) r.cost += Distance(o.distance, points[i], centres[std::size_t(r.assignment[i])]);
  Canonicalise(&r);
  return r;
}

}  // namespace

KMeansResult KMeans(const std::vector<Hist>& points, const KMeansOptions& options) {
  options.Check();
  KMeansResult best;
  if (points.empty()) return best;
  for (const auto& p : points) {
    if (p.size() != points.front().size()) throw Error(ExitCode::kInternal, "KMeans: histograms of different lengths");
  }
  const int k = std::min<int>(options.k, int(points.size()));
  best.cost = std::numeric_limits<double>::max();
  Rng rng(options.seed);
  for (int r = 0; r < options.restarts; ++r) {
    Rng start = rng.Fork(std::uint64_t(r));
    KMeansResult candidate = RunOnce(points, k, options, start);
    // A clearly lower cost wins; near-equal costs keep the earlier start, so that rounding
    // never decides.
    if (candidate.cost < best.cost - 1e-12) best = std::move(candidate);
  }
  return best;
}

}  // namespace protofind
