#pragma once
// Test frames as a camera with lens distortion would take them: each pixel of the distorted
// frame looks up where its ray lands in the pinhole frame (undistortPoints with the camera matrix
// as the new one), the inverse of what the matcher's undistortion does.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "formats/calibration.h"

namespace protofind::testing {

inline cv::Mat Distorted(const cv::Mat& pinhole, const CameraCalibration& c) {
  const cv::Mat k = CameraMatrix(c.camera);
  std::vector<cv::Point2f> at;
  for (int y = 0; y < pinhole.rows; ++y)
    for (int x = 0; x < pinhole.cols; ++x) at.emplace_back(float(x), float(y));
  std::vector<cv::Point2f> pin;
  if (c.fisheye) {
    cv::fisheye::undistortPoints(at, pin, k, cv::Mat(c.distortion, true), cv::Mat(), k);
  } else {
    cv::undistortPoints(at, pin, k, cv::Mat(c.distortion, true), cv::Mat(), k);
  }
  cv::Mat map_x(pinhole.size(), CV_32F), map_y(pinhole.size(), CV_32F);
  for (int y = 0; y < pinhole.rows; ++y)
    for (int x = 0; x < pinhole.cols; ++x) {
      map_x.at<float>(y, x) = pin[std::size_t(y * pinhole.cols + x)].x;
      map_y.at<float>(y, x) = pin[std::size_t(y * pinhole.cols + x)].y;
    }
  cv::Mat out;
  cv::remap(pinhole, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace protofind::testing
