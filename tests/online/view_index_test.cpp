#include "online/search/view_index.h"

#include <gtest/gtest.h>

#include <random>

namespace protofind {
namespace {

// What the index stands for: every view compared, the first of equal ones kept.
int NearestByScan(const std::vector<Eigen::Vector3f>& dirs, const std::vector<float>& logs, const Eigen::Vector3f& dir, float log_distance) {
  int best = -1;
  float best_cost = 1e30f;
  for (std::size_t v = 0; v < dirs.size(); ++v) {
    const float cost = ViewDistance(dir, log_distance, dirs[v], logs[v]);
    if (cost < best_cost) {
      best_cost = cost;
      best = int(v);
    }
  }
  return best;
}

TEST(ViewIndex, GivesTheViewAScanOfAllWouldGive) {
  // Views as a pack holds them: a patch of the sphere (longitudes, latitudes) at a few distances,
  // each direction several times (the same view rolled: equal distances, where the first counts).
  std::vector<Eigen::Vector3f> dirs;
  std::vector<float> logs;
  for (int lon = -30; lon <= 30; lon += 3)
    for (int lat = 20; lat <= 60; lat += 4)
      for (double d : {0.5, 0.6, 0.75})
        for (int copy = 0; copy < 2; ++copy) {
          const double a = lon * M_PI / 180, b = lat * M_PI / 180;
          dirs.push_back(Eigen::Vector3f(float(std::cos(b) * std::cos(a)), float(std::cos(b) * std::sin(a)), float(std::sin(b))).normalized());
          logs.push_back(float(std::log(d)));
        }
  const ViewIndex index(dirs, logs);
  ASSERT_EQ(index.size(), dirs.size());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f), dist(std::log(0.3f), std::log(1.2f));
  int exact_views = 0;
  for (int q = 0; q < 3000; ++q) {
    Eigen::Vector3f dir;
    float log_distance;
    if (q % 3 == 0) {  // on a view exactly (ties between its copies)
      const std::size_t v = std::size_t(q / 3) % dirs.size();
      dir = dirs[v];
      log_distance = logs[v];
      ++exact_views;
    } else if (q % 3 == 1) {  // near the patch
      const std::size_t v = std::size_t(q) % dirs.size();
      dir = (dirs[v] + 0.05f * Eigen::Vector3f(u(rng), u(rng), u(rng))).normalized();
      log_distance = logs[v] + 0.1f * u(rng);
    } else {  // anywhere, the far side of the sphere too
      dir = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
      log_distance = dist(rng);
    }
    ASSERT_EQ(index.Nearest(dir, log_distance), NearestByScan(dirs, logs, dir, log_distance)) << "query " << q;
  }
  EXPECT_EQ(exact_views, 1000);
  // On a view's direction and distance, the first of its copies.
  EXPECT_EQ(index.Nearest(dirs[7], logs[7]), 6);
  // No views: none.
  EXPECT_EQ(ViewIndex().Nearest(Eigen::Vector3f::UnitZ(), 0.f), -1);
  const ViewIndex one({Eigen::Vector3f::UnitX()}, {0.f});
  EXPECT_EQ(one.Nearest(-Eigen::Vector3f::UnitX(), 3.f), 0);
}

}  // namespace
}  // namespace protofind
