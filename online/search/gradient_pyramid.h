#pragma once
// The image side of shape-based matching (Steger; Ulrich et al. PAMI 2012) and of LINE-2D
// (Hinterstoisser et al. PAMI 2012): per pyramid level, Sobel gradients, their direction with
// the polarity dropped, and the direction quantised into 8 bins over [0, pi) as a bit mask.
#include <opencv2/core.hpp>

#include <vector>

namespace protofind {

struct GradientPyramidOptions {
  int levels = 4;             // pyramid levels, level 0 is the full image; [1, 10]
  float min_contrast = 10.f;  // gradient magnitude (grey levels per pixel) below which a pixel has no direction
  void Check() const;         // UsageError naming the field
};

struct GradientLevel {
  cv::Mat magnitude;  // CV_32F, grey levels per pixel
  cv::Mat bins;       // CV_8U, 1 << bin for bins of pi/8 centred on 0, pi/8, ...; 0 below min_contrast
  cv::Mat direction;  // CV_32FC2, the unit gradient (x, y); (0, 0) below min_contrast (its angle mod pi is the direction)
};

// Number of orientation bins of GradientLevel::bins.
inline constexpr int kOrientationBins = 8;
// The bin (0..7) of a direction in radians, polarity ignored.
int OrientationBin(double angle_rad);

// `image` is 8-bit grey or BGR (for colour, each pixel takes the channel with the strongest
// gradient, as LINE-2D does). Levels halve the size (cv::pyrDown) until `levels` or until a side
// would drop under 8 pixels.
std::vector<GradientLevel> BuildGradientPyramid(const cv::Mat& image, const GradientPyramidOptions& options = {});

}  // namespace protofind
