#include "online/refine/free_space.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/error.h"

namespace protofind {
namespace {

TEST(FreeSpace, NearestDepthIsTheWindowsSmallestKnownOneAndUnknownStaysUnknown) {
  cv::Mat d(20, 20, CV_32F, cv::Scalar(2.0f));
  d.at<float>(10, 10) = 1.0f;
  d.at<float>(3, 3) = 0;                                         // unknown
  d.at<float>(4, 3) = std::numeric_limits<float>::quiet_NaN();  // unknown too
  d(cv::Rect(15, 15, 5, 5)).setTo(0);                            // a hole wider than the window
  const DepthFrame f = MakeDepthFrame(d, 2);
  EXPECT_EQ(f.nearest.at<float>(10, 10), 1.0f);
  EXPECT_EQ(f.nearest.at<float>(12, 8), 1.0f);   // within 2 px in x and y
  EXPECT_EQ(f.nearest.at<float>(13, 10), 2.0f);  // 3 px off
  EXPECT_EQ(f.nearest.at<float>(3, 3), 2.0f);    // its neighbours are known
  EXPECT_EQ(f.depth.at<float>(3, 3), 0.0f);
  EXPECT_EQ(f.depth.at<float>(4, 3), 0.0f);      // NaN read as unknown
  EXPECT_EQ(f.nearest.at<float>(18, 18), 0.0f);  // nothing known within the window
  EXPECT_EQ(f.nearest.at<float>(15, 15), 2.0f);
  EXPECT_THROW(MakeDepthFrame(cv::Mat(4, 4, CV_16U, cv::Scalar(1000))), Error);
}

// A square plate 0.1 m wide facing the camera at 0.5 m in front of a wall at 0.8 m.
struct Scene {
  CameraIntrinsics k{500, 500, 99.5, 99.5, 200, 200};
  double plate_z = 0.5, wall_z = 0.8, half = 0.05;
  cv::Mat Depth() const {
    cv::Mat d(k.height, k.width, CV_32F, cv::Scalar(float(wall_z)));
    const int r = int(std::lround(half * k.fx / plate_z));
    d(cv::Rect(int(k.cx) - r, int(k.cy) - r, 2 * r, 2 * r)).setTo(float(plate_z));
    return d;
  }
  // Edge points around the plate's outline and a cross inside it, every 2 mm; of a model `size`
  // times the plate's.
  std::vector<EdgePoint> Points(double size = 1) const {
    std::vector<EdgePoint> out;
    const double h = size * half;
    for (double t = -h; t <= h; t += 0.002 * size) {
      for (const Eigen::Vector3d& p : {Eigen::Vector3d(-h, t, 0), Eigen::Vector3d(h, t, 0), Eigen::Vector3d(t, -h, 0), Eigen::Vector3d(t, h, 0),
                                       Eigen::Vector3d(t, 0, 0), Eigen::Vector3d(0, t, 0)}) {
        out.push_back({p, 0});
      }
    }
    return out;
  }
  Eigen::Isometry3d At(double x_m, double z_m) const {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(x_m, 0, z_m);
    return p;
  }
};

TEST(FreeSpace, APoseWhereTheDepthSeesTheWallBehindItIsSeenThroughAndTheTrueOneNot) {
  const Scene s;
  const DepthFrame depth = MakeDepthFrame(s.Depth());
  const FreeSpace truth = CheckFreeSpace(s.Points(), s.At(0, s.plate_z), s.k, depth);
  EXPECT_GT(truth.tested, 200);
  EXPECT_EQ(truth.seen_through, 0);
  EXPECT_NEAR(truth.scale, 1.0, 0.01);
  // Moved sideways by half its width, at its true size: half of it lies over the wall, which it
  // would hide. (Its scale left to be measured, a plate twice as far away would agree as well:
  // a flat object has no depth of its own.)
  FreeSpaceOptions true_size;
  true_size.scale = 1;
  const FreeSpace beside = CheckFreeSpace(s.Points(), s.At(s.half, s.plate_z), s.k, depth, true_size);
  EXPECT_GT(beside.share(), 0.2);  // its right edge is off the image, untested
  EXPECT_LT(beside.share(), 0.6);
  EXPECT_EQ(beside.scale, 1);
  // A plate 3% smaller 1.5 cm in front of where the depth sees this one (its image the same):
  // seen through, unless the depth's noise is stated as 5 mm (the margin 8 mm + twice that).
  const double nearer = s.plate_z - 0.015, size = nearer / s.plate_z;
  EXPECT_EQ(CheckFreeSpace(s.Points(size), s.At(0, nearer), s.k, depth, true_size).share(), 1.0);
  EXPECT_EQ(CheckFreeSpace(s.Points(size), s.At(0, nearer), s.k, MakeDepthFrame(s.Depth(), kNearestDepthPx, 0.005), true_size).seen_through, 0);
  // Behind the wall it is hidden by it: nothing is seen through.
  EXPECT_EQ(CheckFreeSpace(s.Points(), s.At(0, 1.0), s.k, depth, true_size).seen_through, 0);
}

TEST(FreeSpace, TheScaleIsWhereMostPointsAgreeSoAnOccluderOrAWrongSizeChangeNothing) {
  const Scene s;
  // The model at half the object's size: matched at half the distance, its depths scaled by 2.
  const FreeSpace half_size = CheckFreeSpace(s.Points(0.5), s.At(0, s.plate_z / 2), s.k, MakeDepthFrame(s.Depth()));
  EXPECT_NEAR(half_size.scale, 2.0, 0.02);
  EXPECT_EQ(half_size.seen_through, 0);
  // An occluder at 0.3 m over the plate's left 30%, more than a quarter of its points: the median
  // ratio would be pulled towards 0.6 and the plate's own points would look seen through; the
  // densest ratio stays the plate's.
  cv::Mat d = s.Depth();
  const int r = int(std::lround(s.half * s.k.fx / s.plate_z));
  d(cv::Rect(0, 0, int(s.k.cx) - r + int(0.6 * r), s.k.height)).setTo(0.3f);
  const FreeSpace occluded = CheckFreeSpace(s.Points(), s.At(0, s.plate_z), s.k, MakeDepthFrame(d));
  EXPECT_NEAR(occluded.scale, 1.0, 0.01);
  EXPECT_EQ(occluded.seen_through, 0);
  // Seen where the depth sees only the wall, 4 times as far as the pose: outside the scale's range
  // (0.5-2) nothing agrees; allowed so large a scale, a plate 4 times the model's at the wall would.
  const DepthFrame wall = MakeDepthFrame(cv::Mat(s.k.height, s.k.width, CV_32F, cv::Scalar(float(s.wall_z))));
  const FreeSpace at_quarter = CheckFreeSpace(s.Points(), s.At(0, s.wall_z / 4), s.k, wall);
  EXPECT_EQ(at_quarter.scale, 2.0);
  EXPECT_EQ(at_quarter.share(), 1.0);
  FreeSpaceOptions large;
  large.scale_max = 5;
  EXPECT_EQ(CheckFreeSpace(s.Points(), s.At(0, s.wall_z / 4), s.k, wall, large).seen_through, 0);
  // Unknown depth tests nothing.
  const FreeSpace unknown = CheckFreeSpace(s.Points(), s.At(0, s.plate_z), s.k, MakeDepthFrame(cv::Mat(s.k.height, s.k.width, CV_32F, cv::Scalar(0))));
  EXPECT_EQ(unknown.tested, 0);
  EXPECT_EQ(unknown.share(), 0);
}

}  // namespace
}  // namespace protofind
