#pragma once
// A gradient pyramid whose full-resolution level is made lazily (GradientPyramidOptions::
// lazy_finest) with every pixel not yet made set to what no image gives (NaN gradients, every
// bin): a reader that reads a pixel it did not ask for (GradientLevel::Ensure) shows it in its
// results.
#include <limits>
#include <vector>

#include "online/search/gradient_pyramid.h"

namespace protofind::testing {

inline std::vector<GradientLevel> PoisonedLazyPyramid(const cv::Mat& frame, GradientPyramidOptions o) {
  o.lazy_finest = true;
  std::vector<GradientLevel> p = BuildGradientPyramid(frame, o);
  cv::Mat magnitude = p[0].magnitude, direction = p[0].direction, score_direction = p[0].score_direction, bins = p[0].bins;  // headers of its pixels
  const float nan = std::numeric_limits<float>::quiet_NaN();
  magnitude.setTo(nan);
  direction.setTo(cv::Scalar::all(nan));
  if (!score_direction.empty()) score_direction.setTo(cv::Scalar::all(nan));
  bins.setTo(255);
  return p;
}

}  // namespace protofind::testing
