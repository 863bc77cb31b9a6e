#include "online/stereo/stereo_scale.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "poisoned_level.h"

namespace protofind {
namespace {

// A square plate facing the camera: its model 0.1 m wide, the real one 1.2 times that, so seen
// as large as the model at 0.8 m it stands at 0.96 m; the right camera 6 cm to the right.
struct Plate {
  CameraIntrinsics k{500, 500, 319.5, 239.5, 640, 480};
  double baseline_m = 0.06, model_side_m = 0.1, true_scale = 1.2, monocular_z_m = 0.8;
  // The frame of a camera `dx_px` to the side: the plate's square (in the image, as wide as the
  // model at the monocular distance) shifted by that, soft-edged, on a darker textured ground.
  cv::Mat Frame(double dx_px) const {
    cv::Mat img(k.height, k.width, CV_8U);
    cv::RNG rng(5);
    rng.fill(img, cv::RNG::UNIFORM, 60, 90);
    cv::GaussianBlur(img, img, {5, 5}, 1.5);
    const double half = 0.5 * model_side_m * k.fx / monocular_z_m;
    constexpr int kShift = 4;  // sub-pixel corners
    auto at = [&](double x, double y) { return cv::Point(int(std::lround((x + dx_px) * (1 << kShift))), int(std::lround(y * (1 << kShift)))); };
    const std::vector<cv::Point> square = {at(k.cx - half, k.cy - half), at(k.cx + half, k.cy - half), at(k.cx + half, k.cy + half),
                                           at(k.cx - half, k.cy + half)};
    cv::fillConvexPoly(img, square, cv::Scalar(200), cv::LINE_AA, kShift);
    return img;
  }
  // The model's edge points every 2 mm around the square, with their normals' image angles.
  std::vector<EdgePoint> Points() const {
    std::vector<EdgePoint> out;
    const double h = 0.5 * model_side_m;
    for (double t = -h; t <= h; t += 0.002) {
      out.push_back({Eigen::Vector3d(-h, t, 0), 0});
      out.push_back({Eigen::Vector3d(h, t, 0), 0});
      out.push_back({Eigen::Vector3d(t, -h, 0), M_PI / 2});
      out.push_back({Eigen::Vector3d(t, h, 0), M_PI / 2});
    }
    return out;
  }
  Eigen::Isometry3d MonocularPose() const {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(0, 0, monocular_z_m);
    return p;
  }
};

// The scale comes out as the plate's; on lazily made levels (their pixels not made poisoned) the
// very same numbers as on levels made in full: what the disparity search reads it asks for.
TEST(StereoScale, MeasuresThePlatesScaleTheSameOnLazilyMadeLevels) {
  const Plate plate;
  const double disparity = plate.k.fx * plate.baseline_m / (plate.true_scale * plate.monocular_z_m);
  const cv::Mat left = plate.Frame(0), right = plate.Frame(-disparity);
  GradientPyramidOptions o;
  o.levels = 1;
  StereoFrame full{BuildGradientPyramid(left, o)[0], BuildGradientPyramid(right, o)[0], left, right};
  StereoFrame lazy{testing::PoisonedLazyPyramid(left, o)[0], testing::PoisonedLazyPyramid(right, o)[0], left, right};
  const StereoScale a = MeasureStereoScale(plate.Points(), plate.MonocularPose(), full, plate.k, plate.baseline_m);
  const StereoScale b = MeasureStereoScale(plate.Points(), plate.MonocularPose(), lazy, plate.k, plate.baseline_m);
  ASSERT_TRUE(a.ok) << a.failure;
  EXPECT_NEAR(a.scale, plate.true_scale, 0.01);
  EXPECT_TRUE(a.edges.ok);
  ASSERT_TRUE(b.ok) << b.failure;
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.edges.disparity_px, b.edges.disparity_px);
  EXPECT_EQ(a.edges.samples, b.edges.samples);
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.scale, b.scale);
  // Only around the plate and along its rows towards the right image's shift.
  EXPECT_LT(lazy.left.MadeShare(), 0.3);
  EXPECT_LT(lazy.right.MadeShare(), 0.5);
}

}  // namespace
}  // namespace protofind
