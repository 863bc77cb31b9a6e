#pragma once
// Removes a camera's lens distortion from its frames before they are matched: the maps of
// cv::initUndistortRectifyMap (cv::fisheye's for the equidistant model) made once from the
// calibration, then applied to every frame. The frames come out as the pinhole camera with the
// calibration's own camera matrix would see them, the camera the packs are built for.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "formats/calibration.h"

namespace protofind {

class Undistorter {
 public:
  explicit Undistorter(const CameraCalibration& calibration);
  // In place; InputError when the frame is not of the calibration's size. Depth maps go with
  // cv::INTER_NEAREST: a blend of an object's depth and the background's is a surface that is not there.
  void Apply(cv::Mat* frame, int interpolation = cv::INTER_LINEAR) const;

 private:
  cv::Size size_;
  cv::Mat map_x_, map_y_;
};

}  // namespace protofind
