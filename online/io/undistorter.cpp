#include "online/io/undistorter.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <string>

#include "common/error.h"

namespace protofind {

Undistorter::Undistorter(const CameraCalibration& c) : size_(c.camera.width, c.camera.height) {
  const cv::Mat k = CameraMatrix(c.camera);
  const cv::Mat d(c.distortion, true);
  if (c.fisheye) {
    cv::fisheye::initUndistortRectifyMap(k, d, cv::Mat::eye(3, 3, CV_64F), k, size_, CV_32FC1, map_x_, map_y_);
  } else {
    cv::initUndistortRectifyMap(k, d, cv::Mat(), k, size_, CV_32FC1, map_x_, map_y_);
  }
}

void Undistorter::Apply(cv::Mat* frame, int interpolation) const {
  if (frame->size() != size_) {
    throw InputError("a frame is " + std::to_string(frame->cols) + "x" + std::to_string(frame->rows) + ", its calibration's distortion is for " +
                     std::to_string(size_.width) + "x" + std::to_string(size_.height));
  }
  cv::Mat out;
  cv::remap(*frame, out, map_x_, map_y_, interpolation, cv::BORDER_CONSTANT);
  *frame = out;
}

}  // namespace protofind
