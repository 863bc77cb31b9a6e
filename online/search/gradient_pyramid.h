#pragma once
// The image side of shape-based matching (Steger; Ulrich et al. PAMI 2012) and of LINE-2D
// (Hinterstoisser et al. PAMI 2012): per pyramid level, Sobel gradients, their direction with
// the polarity dropped, and the direction quantised into 8 bins over [0, pi) as a bit mask.
#include <opencv2/core.hpp>

#include <memory>
#include <vector>

namespace protofind {

// The gradient magnitude (grey levels per pixel; a step of h grey levels gives about h / 2) that
// the refined score counts down to, by default (match-online's --score-contrast): from there up
// to min_contrast a point's agreement counts in proportion to the magnitude under it (a half at
// 5, in full from 10). The search and the refinement's edge search keep min_contrast (10): the
// score only decides which pose wins and whether it is kept, and a partly hidden object's visible
// contour is often a weak step (the YCB mug, light on a light table). Measured on scenes of seeds
// the matcher's other settings were not tuned on (300 frames each of the recall bench's YCB mug,
// generated mug, teapot and pitcher up to 25% hidden), recall at MSPD <= 10 px, false positives
// per 100 frames summed over the four:
//   seed 31: before 0.727 / 0.777 / 0.930 / 0.860 (40.4); counting from 7 in full 0.833 / 0.830 /
//            0.937 / 0.897 (42.4); this 0.850 / 0.840 / 0.940 / 0.907 (40.4)
//   seed 23: before 0.713 / 0.817 / 0.950 / 0.877 (38.7); from 7 in full 0.827 / 0.817 / 0.953 /
//            0.923 (41.7); this 0.843 / 0.853 / 0.963 / 0.937 (37.3); unoccluded 0.990-1.000 in
//            all three (false positives 0.6, 2.1, 1.7).
// The old score with a lower --min-refined-score is no match: 0.55 / 0.5 on seed 31 summed 3.38 /
// 3.40 with 51 / 56 false positives (this: 3.54 with 40). The search at 7 as well: as many frames
// at a quarter more time on bench_match; the refinement's edge search at 7: as many at +0.8 ms;
// counting from 6 in full: as many as from 7, more false positives; from 8: fewer. The cost:
// level 0's second direction image, 0.07 ms a frame.
inline constexpr float kDefaultScoreContrast = 5.f;

struct GradientPyramidOptions {
  int levels = 4;             // pyramid levels, level 0 is the full image; [1, 10]
  float min_contrast = 10.f;  // gradient magnitude (grey levels per pixel) below which a pixel has no direction
  float score_contrast = kDefaultScoreContrast;  // level 0's score_direction counts from here (at or above min_contrast: as `direction`)
  // Level 0's gradients made where they are first read (GradientLevel::Ensure), in tiles of 64 x
  // 16 pixels, instead of all at once: it is the most costly level, and a frame's search and
  // refinement read it only at the places the coarser levels point to (on bench_match's frames
  // an eighth of it; the pyramid 1.2 -> 0.5 ms a frame, the search and refinement 0.3 ms slower
  // for the tiles made there and the tests of what is made). match-online and bench_match use it.
  bool lazy_finest = false;
  void Check() const;         // UsageError naming the field
};

class GradientTiles;

struct GradientLevel {
  cv::Mat magnitude;  // CV_32F, grey levels per pixel
  cv::Mat bins;       // CV_8U, 1 << bin for bins of pi/8 centred on 0, pi/8, ...; 0 below min_contrast
  cv::Mat direction;  // CV_32FC2, the unit gradient (x, y); (0, 0) below min_contrast (its angle mod pi is the direction)
  // Level 0 only: what the refined score (RefinePose) reads: the unit gradient as `direction` from
  // min_contrast up, times magnitude / min_contrast between score_contrast and min_contrast, (0, 0)
  // below. Empty on the other levels (and the score reads `direction`).
  cv::Mat score_direction;

  // A lazily made level (GradientPyramidOptions::lazy_finest) holds its pixels only where Ensure
  // has made them: whoever reads the images calls Ensure for the pixels it reads first (from any
  // thread; each tile is made once, the same values whichever thread makes it). For a level made
  // in full, both are no-ops.
  void Ensure(int x_lo, int y_lo, int x_hi, int y_hi) const;  // the pixels x_lo..x_hi, y_lo..y_hi (inclusive, clipped to the image)
  // The pixels nearest to any point of [x_lo, x_hi] x [y_lo, y_hi] and `margin` more on each side.
  void EnsureCovering(double x_lo, double y_lo, double x_hi, double y_hi, int margin) const;
  void EnsureAll() const;
  double MadeShare() const;  // of the level's tiles (by pixels, nearly), made so far; 1 for a level made in full
  bool Made(int x, int y) const;  // whether the pixel is made (false off the image)
  bool lazy() const { return tiles != nullptr; }
  std::shared_ptr<const GradientTiles> tiles;  // null: made in full
};

// Number of orientation bins of GradientLevel::bins.
inline constexpr int kOrientationBins = 8;
// The bin (0..7) of a direction in radians, polarity ignored.
int OrientationBin(double angle_rad);

// `image` is 8-bit grey or BGR (for colour, each pixel takes the channel with the strongest
// gradient, as LINE-2D does). Levels halve the size (cv::pyrDown) until `levels` or until a side
// would drop under 8 pixels. The image is copied: it may change once this returns, also for a
// lazily made level 0.
std::vector<GradientLevel> BuildGradientPyramid(const cv::Mat& image, const GradientPyramidOptions& options = {});

}  // namespace protofind
