// Lens distortion: read from the calibration files and taken out of the frames before matching.
#include "online/io/undistorter.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/files.h"
#include "common/random.h"
#include "distortion_util.h"
#include "test_util.h"

namespace protofind {
namespace {

// A pinhole frame with detail everywhere: smoothed noise and a grid of lines.
cv::Mat TexturedFrame() {
  cv::Mat noise(480, 640, CV_8UC3);
  Rng rng(5);
  for (int y = 0; y < noise.rows; ++y)
    for (int x = 0; x < noise.cols; ++x) noise.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(rng.Below(256)), uchar(rng.Below(256)), uchar(rng.Below(256)));
  cv::GaussianBlur(noise, noise, {0, 0}, 2.0);
  for (int x = 20; x < noise.cols; x += 40) cv::line(noise, {x, 0}, {x, noise.rows - 1}, {250, 250, 250}, 2, cv::LINE_AA);
  for (int y = 20; y < noise.rows; y += 40) cv::line(noise, {0, y}, {noise.cols - 1, y}, {10, 10, 10}, 2, cv::LINE_AA);
  return noise;
}

double MeanDifference(const cv::Mat& a, const cv::Mat& b, const cv::Rect& r) {
  cv::Mat d;
  cv::absdiff(a(r), b(r), d);
  return cv::mean(d.reshape(1))[0];
}

TEST(Undistortion, TakesTheCalibrationsDistortionOutOfAFrame) {
  const cv::Mat pinhole = TexturedFrame();
  CameraCalibration plumb;
  plumb.camera = {525, 525, 319.5, 239.5, 640, 480};
  plumb.distortion = {-0.28, 0.09, 0.001, -0.0005, 0.0};
  CameraCalibration fisheye = plumb;
  fisheye.fisheye = true;
  fisheye.distortion = {0.08, -0.02, 0.004, -0.001};
  const cv::Rect middle(80, 60, 480, 360);  // inside what the distorted frame still sees
  for (const CameraCalibration* c : {&plumb, &fisheye}) {
    const cv::Mat distorted = testing::Distorted(pinhole, *c);
    cv::Mat undone = distorted.clone();
    Undistorter(*c).Apply(&undone);
    const double before = MeanDifference(distorted, pinhole, middle), after = MeanDifference(undone, pinhole, middle);
    EXPECT_GT(before, 15) << (c->fisheye ? "fisheye" : "plumb_bob") << ": the distortion changes the frame";
    // What is left is the two resamplings' blur of the lines (about 3.4 grey levels).
    EXPECT_LT(after, 0.15 * before) << (c->fisheye ? "fisheye" : "plumb_bob") << ": before " << before;
    // The other model with the same numbers leaves the frame further off.
    CameraCalibration other = *c;
    other.fisheye = !c->fisheye;
    other.distortion.resize(other.fisheye ? 4 : 5, 0.0);
    cv::Mat wrong = distorted.clone();
    Undistorter(other).Apply(&wrong);
    EXPECT_GT(MeanDifference(wrong, pinhole, middle), 2 * after) << (c->fisheye ? "fisheye" : "plumb_bob");
  }
  cv::Mat small(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(Undistorter(plumb).Apply(&small), Error);
}

TEST(Undistortion, CalibrationFilesStateTheirModelAndCoefficients) {
  testing::TempDir dir;
  auto ros = [&](const std::string& model, const std::string& data) {
    WriteFileAtomic(dir / "ros.yaml", "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]}\n"
                                      "distortion_model: " + model + "\ndistortion_coefficients: {rows: 1, cols: 5, data: [" + data + "]}\n");
    return dir / "ros.yaml";
  };
  const CameraCalibration f = ReadCameraCalibration(ros("equidistant", "0.1, -0.02, 0.003, 0"));
  EXPECT_TRUE(f.fisheye);
  EXPECT_EQ(f.distortion.size(), 4u);
  const CameraCalibration r = ReadCameraCalibration(ros("rational_polynomial", "-0.2, 0.05, 0, 0, 0, 0.01, 0, 0"));
  EXPECT_FALSE(r.fisheye);
  EXPECT_TRUE(r.has_distortion());
  auto refused = [&](const std::filesystem::path& p, const std::string& needle) {
    try {
      ReadCameraCalibration(p);
      ADD_FAILURE() << p << " was read";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kBadInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  };
  refused(ros("kannala_brandt_8", "0.1, 0, 0, 0"), "kannala_brandt_8");
  refused(ros("equidistant", "0.1, 0, 0, 0, 0"), "equidistant model has 4");
  refused(ros("plumb_bob", "0.1, 0, 0"), "3 distortion coefficients");
  WriteFileAtomic(dir / "cv.yml", "%YAML:1.0\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                                  "   data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 6\n"
                                  "   dt: d\n   data: [0.1, 0, 0, 0, 0, 0]\n");
  refused(dir / "cv.yml", "6 distortion coefficients");
}

}  // namespace
}  // namespace protofind
