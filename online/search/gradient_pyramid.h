#pragma once
// The image side of shape-based matching (Steger; Ulrich et al. PAMI 2012) and of LINE-2D
// (Hinterstoisser et al. PAMI 2012): per pyramid level, Sobel gradients, their direction with
// the polarity dropped, and the direction quantised into 8 bins over [0, pi) as a bit mask.
#include <opencv2/core.hpp>

#include <vector>

namespace protofind {

// The gradient magnitude (grey levels per pixel; a step of h grey levels gives about h / 2) that
// the refined score counts down to, by default (match-online's --score-contrast). The search and
// the refinement's edge search keep min_contrast (10): the score only decides which pose wins and
// whether it is kept, and a partly hidden object's visible contour is often a weak step (the YCB
// mug, light on a light table). Measured on scenes of seeds the matcher's other settings were not
// tuned on (300 frames each of the recall bench's YCB mug, generated mug, teapot and pitcher up to
// 25% hidden): seed 31 0.727 / 0.777 / 0.930 / 0.860 -> 0.833 / 0.830 / 0.937 / 0.897, false
// positives per 100 frames summed over the four 40.4 -> 42.4; seed 23 0.713 / 0.817 / 0.950 /
// 0.877 -> 0.827 / 0.817 / 0.953 / 0.923 (38.7 -> 41.7), unoccluded 0.990-1.000 either way (the
// pitcher lost 2 frames of 300). On the recall bench's own sets (seeds 11 and 7, which the other
// settings were tuned on) the 16 recalls summed 15.08 -> 15.18. The cost: level 0's second
// direction image, 0.1 ms a frame. Every level at 7 (the search too) found as many but cost the
// bench_match frames a quarter more time; 6 as many with more false positives; 8 fewer.
inline constexpr float kDefaultScoreContrast = 7.f;

struct GradientPyramidOptions {
  int levels = 4;             // pyramid levels, level 0 is the full image; [1, 10]
  float min_contrast = 10.f;  // gradient magnitude (grey levels per pixel) below which a pixel has no direction
  float score_contrast = kDefaultScoreContrast;  // the same for level 0's score_direction
  void Check() const;         // UsageError naming the field
};

struct GradientLevel {
  cv::Mat magnitude;  // CV_32F, grey levels per pixel
  cv::Mat bins;       // CV_8U, 1 << bin for bins of pi/8 centred on 0, pi/8, ...; 0 below min_contrast
  cv::Mat direction;  // CV_32FC2, the unit gradient (x, y); (0, 0) below min_contrast (its angle mod pi is the direction)
  // Level 0 only: the unit gradient as `direction`, but (0, 0) only below score_contrast: what
  // the refined score (RefinePose) reads. Empty on the other levels (and the score reads `direction`).
  cv::Mat score_direction;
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
