#include "offline/select/kmeans.h"

#include <gtest/gtest.h>

#include "common/random.h"
#include "offline/select/selection.h"

namespace protofind {
namespace {

// Histograms around `centres`, each a peaked distribution with noise.
std::vector<std::vector<double>> Blobs(const std::vector<int>& peaks, const std::vector<int>& counts, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<std::vector<double>> out;
  for (std::size_t c = 0; c < peaks.size(); ++c) {
    for (int i = 0; i < counts[c]; ++i) {
      std::vector<double> h(32, 0.0);
      double sum = 0;
      for (int b = 0; b < 32; ++b) {
        h[std::size_t(b)] = std::exp(-0.5 * std::pow((b - peaks[c]) / 3.0, 2)) + 0.05 * rng.Uniform();
        sum += h[std::size_t(b)];
      }
      for (double& v : h) v /= sum;
      out.push_back(h);
    }
  }
  return out;
}

TEST(KMeans, FindsSeparatedClustersAndIsDeterministic) {
  const auto points = Blobs({4, 14, 26}, {5, 4, 3}, 11);
  KMeansOptions o;
  o.k = 3;
  const KMeansResult a = KMeans(points, o);
  const KMeansResult b = KMeans(points, o);
  EXPECT_EQ(a.assignment, b.assignment);
  EXPECT_DOUBLE_EQ(a.cost, b.cost);
  // Clusters are numbered by their first member: 0 0 0 0 0 1 1 1 1 2 2 2.
  EXPECT_EQ(a.assignment, (std::vector<int>{0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2}));
}

TEST(KMeans, MoreClustersThanPoints) {
  const auto points = Blobs({4, 20}, {1, 1}, 3);
  KMeansOptions o;
  o.k = 4;
  const KMeansResult r = KMeans(points, o);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, 1}));
}

TEST(Selection, LargestClusterWinsAndGrowAddsNearMisses) {
  auto points = Blobs({6, 6, 24, 15}, {5, 2, 2, 1}, 5);  // 7 of one class (5 + 2 split), 3 outliers
  std::vector<D2Histogram> h;
  for (auto& p : points) h.push_back({p, 1.0, 1.0});
  SelectionOptions o;
  o.d2 = {};
  o.grow = 0.0;
  const SelectionResult plain = SelectInliers(h, o);
  int selected_plain = 0;
  for (bool b : plain.inlier) selected_plain += b;
  for (std::size_t i = 7; i < 10; ++i) EXPECT_FALSE(plain.inlier[i]) << i;
  o.grow = 4.0;
  const SelectionResult grown = SelectInliers(h, o);
  int selected_grown = 0;
  for (bool b : grown.inlier) selected_grown += b;
  EXPECT_GE(selected_grown, selected_plain);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_TRUE(grown.inlier[i]) << i;
  for (std::size_t i = 7; i < 10; ++i) EXPECT_FALSE(grown.inlier[i]) << i;
  EXPECT_EQ(grown.distance_matrix.size(), 10u);
  EXPECT_DOUBLE_EQ(grown.distance_matrix[3][3], 0.0);
}

}  // namespace
}  // namespace protofind
