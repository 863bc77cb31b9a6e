#include "online/search/gradient_pyramid.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>
#include <random>

#include "common/error.h"
#include "soft_step.h"

namespace protofind {
namespace {

using testing::SoftStep;

TEST(GradientPyramid, DirectionIgnoresPolarity) {
  for (int k = 0; k < 8; ++k) {
    const double angle = k * M_PI / 8;
    for (bool flip : {false, true}) {
      const cv::Mat img = flip ? SoftStep(angle, 200, 40) : SoftStep(angle, 40, 200);
      const auto levels = BuildGradientPyramid(img, {1, 10.f});
      // The strongest pixel lies on the edge; its direction is the edge normal, mod pi.
      cv::Point at;
      cv::minMaxLoc(levels[0].magnitude, nullptr, nullptr, nullptr, &at);
      const cv::Vec2f d = levels[0].direction.at<cv::Vec2f>(at);
      const double a = std::atan2(double(d[1]), double(d[0]));
      const double diff = std::abs(std::remainder(a - angle, M_PI));
      EXPECT_LT(diff, 0.12) << "k=" << k << " flip=" << flip;
      EXPECT_EQ(levels[0].bins.at<uchar>(at), 1u << k) << "k=" << k << " flip=" << flip;
    }
  }
}

TEST(GradientPyramid, WeakGradientsHaveNoDirection) {
  const auto strong = BuildGradientPyramid(SoftStep(0, 100, 140), {1, 10.f});
  const auto weak = BuildGradientPyramid(SoftStep(0, 100, 104), {1, 10.f});
  EXPECT_GT(cv::countNonZero(strong[0].bins), 0);
  EXPECT_EQ(cv::countNonZero(weak[0].bins), 0);
  // A flat image has no direction anywhere.
  EXPECT_EQ(cv::countNonZero(BuildGradientPyramid(cv::Mat(32, 32, CV_8U, cv::Scalar(77)))[0].bins), 0);
}

TEST(GradientPyramid, ScoreDirectionCountsWeakerStepsInProportion) {
  // A step whose strongest pixels lie between the score's contrast (5) and the search's (10).
  const double angle = 0.3;
  const auto weak = BuildGradientPyramid(SoftStep(angle, 100, 124), {2, 10.f, 5.f});
  cv::Point at;
  double peak = 0;
  cv::minMaxLoc(weak[0].magnitude, nullptr, &peak, nullptr, &at);
  ASSERT_GE(peak, 5.0);
  ASSERT_LT(peak, 10.0);
  EXPECT_EQ(cv::countNonZero(weak[0].bins), 0);
  EXPECT_EQ(weak[0].direction.at<cv::Vec2f>(at), cv::Vec2f(0, 0));
  // The edge normal, as long as the magnitude over the search's contrast.
  const cv::Vec2f d = weak[0].score_direction.at<cv::Vec2f>(at);
  EXPECT_NEAR(std::hypot(d[0], d[1]), peak / 10, 1e-4);
  EXPECT_LT(std::abs(std::remainder(std::atan2(double(d[1]), double(d[0])) - angle, M_PI)), 0.12);
  // Under the score's contrast: nothing.
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      if (weak[0].magnitude.at<float>(y, x) < 4.99f) {
        EXPECT_EQ(weak[0].score_direction.at<cv::Vec2f>(y, x), cv::Vec2f(0, 0));
      }
    }
  }
  EXPECT_TRUE(weak[1].score_direction.empty());  // level 0 only
  // Where the step is strong enough for the search, both are the same unit gradient.
  const auto strong = BuildGradientPyramid(SoftStep(angle, 100, 160), {1, 10.f, 5.f});
  int compared = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      if (strong[0].magnitude.at<float>(y, x) >= 10.01f) {
        const cv::Vec2f a = strong[0].direction.at<cv::Vec2f>(y, x), b = strong[0].score_direction.at<cv::Vec2f>(y, x);
        EXPECT_NEAR(a[0], b[0], 1e-6);
        EXPECT_NEAR(a[1], b[1], 1e-6);
        compared++;
      }
    }
  }
  EXPECT_GT(compared, 0);
  // The same contrast for both: one image.
  const auto same = BuildGradientPyramid(SoftStep(angle, 100, 124), {1, 10.f, 10.f});
  EXPECT_EQ(same[0].score_direction.data, same[0].direction.data);
  EXPECT_THROW(BuildGradientPyramid(SoftStep(angle, 100, 124), {1, 10.f, -1.f}), Error);
}

TEST(GradientPyramid, LevelsHalveAndStopAtSmallSizes) {
  const auto levels = BuildGradientPyramid(cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3)), {4, 10.f});
  ASSERT_EQ(levels.size(), 4u);
  EXPECT_EQ(levels[1].bins.size(), cv::Size(320, 240));
  EXPECT_EQ(levels[3].bins.size(), cv::Size(80, 60));
  EXPECT_EQ(BuildGradientPyramid(cv::Mat(20, 20, CV_8U, cv::Scalar(0)), {6, 10.f}).size(), 2u);
}

TEST(GradientPyramid, BadInput) {
  EXPECT_THROW(BuildGradientPyramid(cv::Mat()), Error);
  EXPECT_THROW(BuildGradientPyramid(cv::Mat(8, 8, CV_32F)), Error);
  EXPECT_THROW(BuildGradientPyramid(cv::Mat(8, 8, CV_8U), {0, 10.f}), Error);
  EXPECT_EQ(OrientationBin(-0.01), 0);
  EXPECT_EQ(OrientationBin(M_PI - 0.01), 0);
  EXPECT_EQ(OrientationBin(M_PI / 2), 4);
}

}  // namespace
}  // namespace protofind

namespace protofind {
namespace {

TEST(GradientPyramid, DirectionsAndBinsMatchTheExactGradientEverywhere) {
  // A disc: every gradient direction occurs on its rim. The exact gradient: OpenCV's float
  // Sobel of the same image.
  cv::Mat img(96, 96, CV_8U, cv::Scalar(20));
  cv::circle(img, {48, 48}, 30, cv::Scalar(220), cv::FILLED, cv::LINE_AA);
  const auto level = BuildGradientPyramid(img, {1, 10.f})[0];
  cv::Mat gx, gy;
  cv::Sobel(img, gx, CV_64F, 1, 0, 3);
  cv::Sobel(img, gy, CV_64F, 0, 1, 3);
  int checked = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double ex = gx.at<double>(y, x), ey = gy.at<double>(y, x), len = std::hypot(ex, ey);
      EXPECT_NEAR(level.magnitude.at<float>(y, x), len / 8, 1e-3);
      if (len / 8 < 10.0) {
        EXPECT_EQ(level.bins.at<uchar>(y, x), 0) << x << "," << y;
        continue;
      }
      const auto d = level.direction.at<cv::Vec2f>(y, x);
      EXPECT_NEAR(d[0], ex / len, 1e-6);
      EXPECT_NEAR(d[1], ey / len, 1e-6);
      EXPECT_EQ(level.bins.at<uchar>(y, x), 1 << OrientationBin(std::atan2(ey, ex))) << x << "," << y;
      checked++;
    }
  EXPECT_GT(checked, 300);
}

TEST(GradientPyramid, ColourTakesTheStrongestChannelOfOpenCvsSobelToTheBit) {
  // Noise in three channels, an odd size: per pixel the channel whose 16-bit Sobel (OpenCV's, of
  // the whole image, borders reflected) is strongest, the first of equals; its magnitude, unit
  // direction and bin exactly as for a grey image of that channel there.
  cv::Mat img(67, 101, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::GaussianBlur(img, img, {3, 3}, 0.8);
  const float min_contrast = 10.f;
  const auto level = BuildGradientPyramid(img, {1, min_contrast})[0];
  std::vector<cv::Mat> planes;
  cv::split(img, planes);
  std::vector<cv::Mat> gx(3), gy(3), grey(3);
  for (int c = 0; c < 3; ++c) {
    cv::Sobel(planes[std::size_t(c)], gx[std::size_t(c)], CV_16S, 1, 0, 3);
    cv::Sobel(planes[std::size_t(c)], gy[std::size_t(c)], CV_16S, 0, 1, 3);
  }
  int differing = 0, strong = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      int best = 0, best_q = -1;
      for (int c = 0; c < 3; ++c) {
        const int u = gx[std::size_t(c)].at<short>(y, x), v = gy[std::size_t(c)].at<short>(y, x), q = u * u + v * v;
        if (q > best_q) {
          best_q = q;
          best = c;
        }
      }
      const float u = gx[std::size_t(best)].at<short>(y, x), v = gy[std::size_t(best)].at<short>(y, x);
      const float len = std::sqrt(float(best_q));
      differing += level.magnitude.at<float>(y, x) != 0.125f * len;
      const bool is_strong = float(best_q) >= 64.f * min_contrast * min_contrast;
      strong += is_strong;
      const auto d = level.direction.at<cv::Vec2f>(y, x);
      if (!is_strong) {
        differing += d[0] != 0.f || d[1] != 0.f || level.bins.at<uchar>(y, x) != 0;
        continue;
      }
      const float inv = 1.f / std::max(len, 1.f);
      differing += d[0] != u * inv || d[1] != v * inv;
      differing += level.bins.at<uchar>(y, x) != (1 << OrientationBin(std::atan2(v, u)));
    }
  EXPECT_EQ(differing, 0);
  EXPECT_GT(strong, 2000);
}

// Whether two levels' images are equal, to the bit, in the pixels x0..x1, y0..y1 (and both have
// a score_direction or neither).
bool SamePixels(const GradientLevel& a, const GradientLevel& b, int x0, int y0, int x1, int y1) {
  bool same = true;
  for (int y = y0; y <= y1; ++y) {
    const std::size_t n = std::size_t(x1 - x0 + 1);
    same = same && std::memcmp(a.magnitude.ptr<float>(y) + x0, b.magnitude.ptr<float>(y) + x0, 4 * n) == 0;
    same = same && std::memcmp(a.bins.ptr<uchar>(y) + x0, b.bins.ptr<uchar>(y) + x0, n) == 0;
    same = same && std::memcmp(a.direction.ptr<float>(y) + 2 * x0, b.direction.ptr<float>(y) + 2 * x0, 8 * n) == 0;
    if (a.score_direction.empty() || b.score_direction.empty()) {
      same = same && a.score_direction.empty() == b.score_direction.empty();
    } else {
      same = same && std::memcmp(a.score_direction.ptr<float>(y) + 2 * x0, b.score_direction.ptr<float>(y) + 2 * x0, 8 * n) == 0;
    }
  }
  return same;
}

TEST(GradientPyramid, LazyFinestLevelIsMadeWhereAskedToTheBitOfTheFullOne) {
  // Noise in three channels (a gradient nearly everywhere), sizes that are no multiple of a tile.
  cv::Mat img(203, 301, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::GaussianBlur(img, img, {3, 3}, 0.8);
  GradientPyramidOptions o;
  o.levels = 3;
  const auto full = BuildGradientPyramid(img, o);
  o.lazy_finest = true;
  const auto lazy = BuildGradientPyramid(img, o);
  ASSERT_EQ(lazy.size(), full.size());
  EXPECT_FALSE(full[0].lazy());
  ASSERT_TRUE(lazy[0].lazy());
  EXPECT_FALSE(lazy[1].lazy());  // only level 0
  EXPECT_TRUE(SamePixels(full[1], lazy[1], 0, 0, full[1].bins.cols - 1, full[1].bins.rows - 1));
  EXPECT_EQ(lazy[0].MadeShare(), 0.0);
  EXPECT_EQ(full[0].MadeShare(), 1.0);
  // A small region: made, a small share of the level; regions off the image make nothing.
  lazy[0].Ensure(100, 50, 120, 60);
  EXPECT_TRUE(SamePixels(full[0], lazy[0], 100, 50, 120, 60));
  EXPECT_GT(lazy[0].MadeShare(), 0.0);
  EXPECT_LT(lazy[0].MadeShare(), 0.1);
  const double share = lazy[0].MadeShare();
  lazy[0].Ensure(-50, -50, -1, -1);
  lazy[0].Ensure(301, 0, 400, 300);
  EXPECT_EQ(lazy[0].MadeShare(), share);
  // Corners, half outside, and many overlapping regions from two threads at once.
  lazy[0].Ensure(-10, -10, 5, 5);
  lazy[0].Ensure(290, 190, 350, 250);
  EXPECT_TRUE(SamePixels(full[0], lazy[0], 0, 0, 5, 5));
  EXPECT_TRUE(SamePixels(full[0], lazy[0], 290, 190, 300, 202));
  std::mt19937 rng(3);
  std::vector<cv::Rect> regions;
  for (int i = 0; i < 400; ++i) {
    const int x = int(rng() % 301), y = int(rng() % 203);
    regions.emplace_back(x, y, 1 + int(rng() % 70), 1 + int(rng() % 40));
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    tbb::parallel_for(std::size_t(0), regions.size(), [&](std::size_t i) {
      const cv::Rect& r = regions[i];
      lazy[0].Ensure(r.x, r.y, r.x + r.width - 1, r.y + r.height - 1);
    });
  }
  int wrong = 0;
  for (const cv::Rect& r : regions) {
    const cv::Rect in = r & cv::Rect(0, 0, 301, 203);
    wrong += !SamePixels(full[0], lazy[0], in.x, in.y, in.x + in.width - 1, in.y + in.height - 1);
  }
  EXPECT_EQ(wrong, 0);
  lazy[0].EnsureAll();
  EXPECT_EQ(lazy[0].MadeShare(), 1.0);
  EXPECT_TRUE(SamePixels(full[0], lazy[0], 0, 0, 300, 202));
}

TEST(GradientPyramid, CoarseLevelsAreOpenCvsPyrDownToTheBitOnAnyThreadCount) {
  // The levels' images are made in bands of rows, one per thread: each level's gradients equal
  // those of the image cv::pyrDown makes of the whole level above, odd sizes and grey too.
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(301, 203), cv::Size(131, 67)})
    for (const int type : {CV_8UC3, CV_8UC1})
      for (const int threads : {1, 2}) {
        cv::Mat img(size, type);
        cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
        cv::GaussianBlur(img, img, {3, 3}, 0.8);
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
        GradientPyramidOptions o;
        o.levels = 4;
        const auto pyramid = BuildGradientPyramid(img, o);
        ASSERT_GE(pyramid.size(), 3u);
        cv::Mat above = img;
        for (std::size_t l = 1; l < pyramid.size(); ++l) {
          cv::Mat down;
          cv::pyrDown(above, down);
          GradientPyramidOptions one;
          one.levels = 1;
          GradientLevel expected = BuildGradientPyramid(down, one)[0];
          expected.score_direction = cv::Mat();  // a level 0's own; the coarse levels have none
          ASSERT_EQ(pyramid[l].bins.size(), down.size());
          EXPECT_TRUE(SamePixels(pyramid[l], expected, 0, 0, down.cols - 1, down.rows - 1)) << size << " type " << type << " threads " << threads << " level " << l;
          above = down;
        }
      }
}

}  // namespace
}  // namespace protofind
