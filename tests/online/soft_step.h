#pragma once
// A 64 x 64 grey test image: a straight step edge with a soft (anti-aliased) profile, as a lens
// gives it.
#include <opencv2/core.hpp>

#include <cmath>

namespace protofind::testing {

// The grey level changes from a to b across the line through the image's centre (31.5, 31.5)
// whose normal has angle `angle_rad` (0: a vertical edge, a on the left).
inline cv::Mat SoftStep(double angle_rad, uchar a, uchar b) {
  cv::Mat img(64, 64, CV_8U);
  const double nx = std::cos(angle_rad), ny = std::sin(angle_rad);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      const double t = 0.5 + 0.5 * std::tanh(((x - 31.5) * nx + (y - 31.5) * ny) / 1.2);
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(a + (b - a) * t);
    }
  }
  return img;
}

}  // namespace protofind::testing
