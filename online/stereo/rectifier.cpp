#include "online/stereo/rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <string>

#include "common/error.h"

namespace protofind {

namespace {

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat c;
  cv::eigen2cv(m, c);
  return c;
}

}  // namespace

StereoRectifier::StereoRectifier(const StereoCalibration& s, cv::Size size) : size_(size) {
  if (s.left.camera.width != size.width || s.left.camera.height != size.height) {
    throw InputError("the stereo calibration is for " + std::to_string(s.left.camera.width) + "x" + std::to_string(s.left.camera.height) +
                     " frames, but the frames are " + std::to_string(size.width) + "x" + std::to_string(size.height));
  }
  if (s.rectified) return;
  cv::initUndistortRectifyMap(CameraMatrix(s.left.camera), cv::Mat(s.left.distortion), ToCv(s.R1), ToCv(s.P1), size, CV_32FC1, map_lx_, map_ly_);
  cv::initUndistortRectifyMap(CameraMatrix(s.right.camera), cv::Mat(s.right.distortion), ToCv(s.R2), ToCv(s.P2), size, CV_32FC1, map_rx_, map_ry_);
}

void StereoRectifier::Rectify(cv::Mat* left, cv::Mat* right) const {
  if (left->size() != size_ || right->size() != size_) {
    throw InputError("a stereo frame is " + std::to_string(left->cols) + "x" + std::to_string(left->rows) + " / " + std::to_string(right->cols) +
                     "x" + std::to_string(right->rows) + ", the calibration " + std::to_string(size_.width) + "x" + std::to_string(size_.height));
  }
  if (passthrough()) return;
  cv::Mat a, b;
  cv::remap(*left, a, map_lx_, map_ly_, cv::INTER_LINEAR);
  cv::remap(*right, b, map_rx_, map_ry_, cv::INTER_LINEAR);
  *left = a;
  *right = b;
}

}  // namespace protofind
