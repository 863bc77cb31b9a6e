#include "offline/views/view_sampling.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"

namespace protofind {
namespace {

PoseRange Range() {
  PoseRange r;
  r.longitude_min_rad = -0.15;
  r.longitude_max_rad = 0.15;
  r.latitude_min_rad = 0.3;
  r.latitude_max_rad = 0.5;
  r.distance_min_m = 0.6;
  r.distance_max_m = 0.7;
  r.camera = {500, 500, 320, 240, 640, 480};
  return r;
}

Eigen::Vector2d Project(const Eigen::Isometry3d& camera_from_object, const CameraIntrinsics& k, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = camera_from_object * p;
  return {k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy};
}

TEST(ViewSampling, CameraLooksAtTheObjectWithZUp) {
  const ViewPose v{0.3, 0.0, 1.0};
  const Eigen::Isometry3d t = v.camera_from_object();
  EXPECT_TRUE((t * Eigen::Vector3d::Zero()).isApprox(Eigen::Vector3d(0, 0, 1), 1e-12));
  const CameraIntrinsics k{500, 500, 320, 240, 640, 480};
  EXPECT_LT(Project(t, k, {0, 0, 0.1}).y(), 240.0) << "object +z is image-up";
  EXPECT_TRUE(t.linear().isUnitary(1e-12));
  EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-12);
  // Straight from above: still a proper rotation.
  const ViewPose above{0.0, M_PI / 2, 1.0};
  EXPECT_NEAR(above.camera_from_object().linear().determinant(), 1.0, 1e-12);
}

TEST(ViewSampling, NeighbouringViewsDifferByAboutAPixel) {
  const double radius = 0.06;
  const auto levels = SampleViews(Range(), radius, {1.0, 3});
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_GT(levels[0].views.size(), levels[1].views.size());
  EXPECT_GT(levels[1].views.size(), levels[2].views.size());
  // Points on the model's bounding sphere move at most ~2^level pixels between a view and its
  // nearest neighbour on the same level.
  std::vector<Eigen::Vector3d> sphere;
  for (int i = 0; i < 200; ++i) {
    const double z = -1 + 2 * (i + 0.5) / 200, a = i * 2.399963;
    sphere.push_back(radius * Eigen::Vector3d(std::sqrt(1 - z * z) * std::cos(a), std::sqrt(1 - z * z) * std::sin(a), z));
  }
  for (const auto& lv : levels) {
    double worst = 0;
    for (std::size_t i = 0; i < lv.views.size(); i += 11) {
      double nearest = 1e9;
      const auto ti = lv.views[i].camera_from_object();
      for (std::size_t j = 0; j < lv.views.size(); ++j) {
        const auto& a = lv.views[i];
        const auto& b = lv.views[j];
        // Only views that can be neighbours.
        if (j == i || std::abs(a.latitude_rad - b.latitude_rad) > 3 * lv.angle_step_rad ||
            std::abs(a.longitude_rad - b.longitude_rad) > 6 * lv.angle_step_rad ||
            std::abs(std::log(a.distance_m / b.distance_m)) > 3 * std::log(lv.distance_ratio)) {
          continue;
        }
        const auto tj = lv.views[j].camera_from_object();
        double move = 0;
        for (const auto& p : sphere) move = std::max(move, (Project(ti, Range().camera, p) - Project(tj, Range().camera, p)).norm());
        nearest = std::min(nearest, move);
      }
      worst = std::max(worst, nearest);
    }
    EXPECT_LE(worst, 1.6 * std::pow(2.0, lv.level)) << "level " << lv.level;
    EXPECT_GE(worst, 0.3 * std::pow(2.0, lv.level)) << "level " << lv.level << " is denser than it needs to be";
  }
  // Every view knows a parent on the next coarser level.
  for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
    ASSERT_EQ(levels[l].parent.size(), levels[l].views.size());
    for (int p : levels[l].parent) {
      EXPECT_GE(p, 0);
      EXPECT_LT(p, int(levels[l + 1].views.size()));
    }
  }
  for (int p : levels.back().parent) EXPECT_EQ(p, -1);
}

TEST(ViewSampling, ParentIsTheNearestCoarserViewAndCountsAgree) {
  PoseRange r = Range();
  r.longitude_min_rad = -M_PI;
  r.longitude_max_rad = M_PI;  // the seam at +-180 degrees must find parents across it
  r.latitude_min_rad = -0.2;
  r.latitude_max_rad = M_PI / 2;
  r.distance_min_m = 0.5;
  r.distance_max_m = 1.0;
  const ViewSamplingOptions options{2.0, 3};
  const auto levels = SampleViews(r, 0.06, options);
  for (int l = 0; l < 3; ++l) EXPECT_EQ(CountViews(r, 0.06, options, l), levels[std::size_t(l)].views.size());
  auto dir = [](const ViewPose& v) {
    return Eigen::Vector3d(std::cos(v.latitude_rad) * std::cos(v.longitude_rad), std::cos(v.latitude_rad) * std::sin(v.longitude_rad),
                           std::sin(v.latitude_rad));
  };
  for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
    const auto& fine = levels[l].views;
    const auto& coarse = levels[l + 1].views;
    for (std::size_t i = 0; i < fine.size(); i += 7) {
      // Brute force: the nearest distance shell, then the smallest angle in it.
      double best_ratio = 1e9;
      for (const auto& c : coarse) best_ratio = std::min(best_ratio, std::abs(std::log(fine[i].distance_m / c.distance_m)));
      double best_angle = 1e9;
      for (const auto& c : coarse) {
        if (std::abs(std::abs(std::log(fine[i].distance_m / c.distance_m)) - best_ratio) > 1e-12) continue;
        best_angle = std::min(best_angle, std::acos(std::clamp(dir(fine[i]).dot(dir(c)), -1.0, 1.0)));
      }
      const auto& p = coarse[std::size_t(levels[l].parent[i])];
      EXPECT_NEAR(std::acos(std::clamp(dir(fine[i]).dot(dir(p)), -1.0, 1.0)), best_angle, 1e-9) << "level " << l << " view " << i;
      EXPECT_NEAR(std::abs(std::log(fine[i].distance_m / p.distance_m)), best_ratio, 1e-12);
    }
  }
}

TEST(ViewSampling, FinestLevelSkipsTheLargestLevels) {
  const auto all = SampleViews(Range(), 0.06, {1.0, 3, 0});
  const auto coarse = SampleViews(Range(), 0.06, {1.0, 3, 1});
  ASSERT_EQ(coarse.size(), 2u);
  EXPECT_EQ(coarse[0].level, 1);
  EXPECT_EQ(coarse[0].views.size(), all[1].views.size());
  EXPECT_EQ(coarse[0].parent, all[1].parent);
  EXPECT_THROW(SampleViews(Range(), 0.06, {1.0, 3, 3}), Error);
}

TEST(ViewSampling, FullCircleDoesNotRepeatAndBadInputIsRefused) {
  PoseRange r = Range();
  r.longitude_min_rad = -M_PI;
  r.longitude_max_rad = M_PI;
  r.latitude_min_rad = r.latitude_max_rad = 0.3;
  r.distance_min_m = r.distance_max_m = 0.8;
  const auto levels = SampleViews(r, 0.05, {4.0, 1});
  const auto& v = levels[0].views;
  ASSERT_GT(v.size(), 3u);
  EXPECT_GT(std::abs(v.back().longitude_rad - (v.front().longitude_rad + 2 * M_PI)), 1e-6) << "-180 and +180 are one view";
  EXPECT_THROW(SampleViews(r, 0.0), Error);
  EXPECT_THROW(SampleViews(r, 0.05, {0.0, 2}), Error);
  r.distance_min_m = -1;
  EXPECT_THROW(SampleViews(r, 0.05), Error);
}

}  // namespace
}  // namespace protofind
