#pragma once
// Rectification of a stereo pair for matching: the maps of cv::initUndistortRectifyMap computed
// once from a StereoCalibration, then applied to every pair. A pair that is already rectified
// (R1 = R2 = I, no distortion) passes through unchanged.
#include <opencv2/core.hpp>

#include "formats/calibration.h"

namespace protofind {

class StereoRectifier {
 public:
  // `size`: the frames' size (the calibration's image size must equal it; InputError otherwise).
  StereoRectifier(const StereoCalibration& calibration, cv::Size size);
  // Rectifies both frames in place (InputError when their size is not the calibration's).
  void Rectify(cv::Mat* left, cv::Mat* right) const;
  bool passthrough() const { return map_lx_.empty(); }
  cv::Size size() const { return size_; }

 private:
  cv::Size size_;
  cv::Mat map_lx_, map_ly_, map_rx_, map_ry_;
};

}  // namespace protofind
