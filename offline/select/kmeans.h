#pragma once
// k-means over histograms with a pluggable distance, seeded k-means++ starts and restarts, so
// that the clustering is stable and repeatable (Klank et al. 2009, section III-B, use k = 4).
#include <cstdint>
#include <vector>

#include "offline/select/histogram_distance.h"

namespace protofind {

struct KMeansOptions {
  int k = 4;                   // clusters; more than the points gives one point per cluster
  int restarts = 16;           // independent seeded starts; the lowest cost wins
  int max_iterations = 100;    // per start
  std::uint64_t seed = 1;
  HistogramDistance distance = HistogramDistance::kL1Cdf;
  void Check() const;
};

struct KMeansResult {
  std::vector<int> assignment;               // cluster of each point, clusters numbered by first member
  std::vector<std::vector<double>> centres;  // mean histogram of each cluster
  double cost = 0.0;                         // summed distance of points to their centres
};

KMeansResult KMeans(const std::vector<std::vector<double>>& points, const KMeansOptions& options);

}  // namespace protofind
