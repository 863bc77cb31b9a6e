#include "online/search/gradient_pyramid.h"

#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <cmath>

#include "common/error.h"

namespace protofind {

void GradientPyramidOptions::Check() const {
  if (levels < 1 || levels > 10) throw UsageError("levels: " + std::to_string(levels) + " is outside [1, 10]");
  if (!(min_contrast >= 0.f)) throw UsageError("min_contrast: must be >= 0");
  if (!(score_contrast >= 0.f)) throw UsageError("score_contrast: must be >= 0");
}

int OrientationBin(double angle_rad) {
  // fmod(a, pi): for |a| < 2 pi it is a, a - pi or a + pi, each exact, so without the call there
  // (the top-level scan bins every feature of every view at every roll: 550k a frame for a teapot).
  double a = angle_rad;
  if (!(std::abs(a) < 2 * M_PI)) {
    a = std::fmod(a, M_PI);
  } else if (a >= M_PI) {
    a -= M_PI;
  } else if (a <= -M_PI) {
    a += M_PI;
  }
  if (a < 0) a += M_PI;
  return int(std::floor(a / (M_PI / kOrientationBins) + 0.5)) % kOrientationBins;
}

namespace {

// tan of the bin borders 11.25, 33.75, 56.25 and 78.75 degrees.
constexpr float kBinBorderTan[4] = {0.19891237f, 0.66817864f, 1.49660576f, 5.02733949f};

// One row: from the channels' Sobel responses (planar, `C` of them) to magnitude, unit
// direction and bin. Branch-free loops over plain arrays, so that they vectorise.
// With `score_direction` (level 0), that as well: where the gradient's square reaches
// `score_squared`, the unit gradient times min(1, its magnitude / `min_contrast`). The unit
// gradient is made once, where either threshold is reached, and the search's direction keeps it
// or zero (x 1 or x 0: the same floats as from its own threshold).
template <int C>
__attribute__((target_clones("avx2", "default"))) void GradientRow(const short* const* gx, const short* const* gy, int cols, float min_contrast, float min_squared,
                                                                   float score_squared, float* __restrict scratch, float* __restrict magnitude,
                                                                   float* __restrict direction, float* __restrict score_direction, uchar* __restrict bins) {
  float* __restrict ux = scratch;
  float* __restrict uy = scratch + cols;
  float* __restrict squared = scratch + 2 * cols;
  const float per_magnitude = 1.f / std::max(min_contrast, 1e-6f);
  const float lower_squared = score_direction == nullptr ? min_squared : std::min(min_squared, score_squared);
  const short* __restrict x0 = gx[0];
  const short* __restrict y0 = gy[0];
  const short* __restrict x1 = gx[C > 1 ? 1 : 0];
  const short* __restrict y1 = gy[C > 1 ? 1 : 0];
  const short* __restrict x2 = gx[C > 2 ? 2 : 0];
  const short* __restrict y2 = gy[C > 2 ? 2 : 0];
  for (int x = 0; x < cols; ++x) {
    int bx = x0[x], by = y0[x], bq = bx * bx + by * by;
    if constexpr (C == 3) {
      const int u1 = x1[x], v1 = y1[x], q1 = u1 * u1 + v1 * v1;
      const int u2 = x2[x], v2 = y2[x], q2 = u2 * u2 + v2 * v2;
      const bool m1 = q1 > bq;
      bx = m1 ? u1 : bx;
      by = m1 ? v1 : by;
      bq = m1 ? q1 : bq;
      const bool m2 = q2 > bq;
      bx = m2 ? u2 : bx;
      by = m2 ? v2 : by;
      bq = m2 ? q2 : bq;
    }
    const float u = float(bx), v = float(by), w = float(bq);
    const float len = std::sqrt(w);
    magnitude[x] = 0.125f * len;
    squared[x] = w;
    const float inv = (w >= lower_squared ? 1.f : 0.f) / std::max(len, 1.f);
    ux[x] = u * inv;
    uy[x] = v * inv;
    // The bin, polarity ignored, by comparisons instead of atan2 (the same bin as
    // OrientationBin of the angle, except exactly on a border): fold to y >= 0, count the
    // borders c_i the angle from the nearer x axis passes (k = sum c_i, c_i only when c_i-1),
    // mirror for x < 0. 1 << k is 1 + c0 + 2 c1 + 4 c2 + 8 c3; 1 << ((8 - k) & 7) is
    // 256 - 128 c0 - 64 c1 - 32 c2 - 16 c3, or 1 when k = 0.
    const int flip = int(v < 0) | (int(v == 0) & int(u < 0));
    const float fu = flip ? -u : u, fv = flip ? -v : v, au = std::abs(fu);
    const int c0 = fv > au * kBinBorderTan[0], c1 = fv > au * kBinBorderTan[1], c2 = fv > au * kBinBorderTan[2], c3 = fv > au * kBinBorderTan[3];
    const int right = 1 + c0 + 2 * c1 + 4 * c2 + 8 * c3, left = 256 - 128 * c0 - 64 * c1 - 32 * c2 - 16 * c3 - 255 * (1 - c0);
    bins[x] = uchar((fu >= 0 ? right : left) * int(w >= min_squared));
  }
  if (score_direction == nullptr) {
    for (int x = 0; x < cols; ++x) {
      direction[2 * x] = ux[x];
      direction[2 * x + 1] = uy[x];
    }
    return;
  }
  for (int x = 0; x < cols; ++x) {
    const float strong = squared[x] >= min_squared ? 1.f : 0.f;
    direction[2 * x] = ux[x] * strong;
    direction[2 * x + 1] = uy[x] * strong;
    const float weight = squared[x] >= score_squared ? std::min(1.f, magnitude[x] * per_magnitude) : 0.f;
    score_direction[2 * x] = ux[x] * weight;
    score_direction[2 * x + 1] = uy[x] * weight;
  }
}

// One row of the 3x3 Sobel of an 8-bit plane, as cv::Sobel(ksize 3, CV_16S) gives it for the
// whole image (borders reflected without repeating the edge pixel): `up`, `mid` and `down` are
// the rows above, at and below (reflected at the image's first and last row); `v` and `d` are
// scratch. Exact in 16 bits.
__attribute__((target_clones("avx2", "default"))) void SobelRow(const uchar* __restrict up, const uchar* __restrict mid, const uchar* __restrict down,
                                                                int cols, short* __restrict v, short* __restrict d, short* __restrict dx,
                                                                short* __restrict dy) {
  for (int x = 0; x < cols; ++x) {
    v[x] = short(up[x] + 2 * mid[x] + down[x]);  // smoothed down the column, for dx
    d[x] = short(down[x] - up[x]);               // differenced down the column, for dy
  }
  for (int x = 1; x < cols - 1; ++x) {
    dx[x] = short(v[x + 1] - v[x - 1]);
    dy[x] = short(d[x - 1] + 2 * d[x] + d[x + 1]);
  }
  // The first and last columns' outer neighbours are their inner ones, reflected.
  dx[0] = 0;
  dy[0] = short(2 * d[1] + 2 * d[0]);
  dx[cols - 1] = 0;
  dy[cols - 1] = short(2 * d[cols - 2] + 2 * d[cols - 1]);
}

// `score_contrast` < 0: no score_direction.
GradientLevel Gradients(const cv::Mat& image, float min_contrast, float score_contrast) {
  GradientLevel level;
  // Per row: each channel's 16-bit Sobel, then per pixel the channel with the strongest
  // gradient; bands of rows in parallel, with no full-size Sobel images in between.
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  const int cols = image.cols, rows = image.rows, nc = int(channels.size());
  level.magnitude.create(image.size(), CV_32F);
  level.bins.create(image.size(), CV_8U);
  level.direction.create(image.size(), CV_32FC2);
  const bool own_score_direction = score_contrast >= 0 && score_contrast < min_contrast;  // else none, or `direction` itself
  if (own_score_direction) level.score_direction.create(image.size(), CV_32FC2);
  // Magnitudes divided by 8 so that a step of h grey levels gives about h / 2 per pixel over
  // the 3-pixel Sobel support, independent of the kernel's weights.
  const float min_squared = std::max(1.f, 64.f * min_contrast * min_contrast);
  const float score_squared = std::max(1.f, 64.f * score_contrast * score_contrast);
  tbb::parallel_for(tbb::blocked_range<int>(0, rows, 60), [&](const tbb::blocked_range<int>& band) {
    std::vector<short> sobel(std::size_t(cols) * std::size_t(2 * nc + 2));
    std::vector<float> scratch(3 * static_cast<std::size_t>(cols));
    const short* gx[3];
    const short* gy[3];
    for (int y = band.begin(); y < band.end(); ++y) {
      const int above = y > 0 ? y - 1 : std::min(1, rows - 1), below = y + 1 < rows ? y + 1 : std::max(0, rows - 2);
      short* v = sobel.data() + std::size_t(2 * nc) * std::size_t(cols);
      short* d = v + cols;
      for (int c = 0; c < nc; ++c) {
        const cv::Mat& plane = channels[std::size_t(c)];
        short* dx = sobel.data() + std::size_t(2 * c) * std::size_t(cols);
        short* dy = dx + cols;
        SobelRow(plane.ptr<uchar>(above), plane.ptr<uchar>(y), plane.ptr<uchar>(below), cols, v, d, dx, dy);
        gx[c] = dx;
        gy[c] = dy;
      }
      float* m = level.magnitude.ptr<float>(y);
      float* dir = level.direction.ptr<float>(y);
      float* score_dir = level.score_direction.empty() ? nullptr : level.score_direction.ptr<float>(y);
      uchar* b = level.bins.ptr<uchar>(y);
      if (nc == 3) {
        GradientRow<3>(gx, gy, cols, min_contrast, min_squared, score_squared, scratch.data(), m, dir, score_dir, b);
      } else {
        GradientRow<1>(gx, gy, cols, min_contrast, min_squared, score_squared, scratch.data(), m, dir, score_dir, b);
      }
    }
  });
  if (score_contrast >= 0 && !own_score_direction) level.score_direction = level.direction;
  return level;
}

}  // namespace

std::vector<GradientLevel> BuildGradientPyramid(const cv::Mat& image, const GradientPyramidOptions& options) {
  options.Check();
  if (image.empty()) throw InputError("gradient pyramid: the image is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw InputError("gradient pyramid: expected an 8-bit grey or BGR image, got type " + std::to_string(image.type()));
  }
  // The full image's gradients while the coarser images are made, then the coarser levels'
  // gradients all at once: their few bands of rows would leave threads idle one after the other.
  std::vector<cv::Mat> images = {image};
  GradientLevel full;
  tbb::task_group finest;
  finest.run([&] { full = Gradients(image, options.min_contrast, options.score_contrast); });
  while (int(images.size()) < options.levels && images.back().cols / 2 >= 8 && images.back().rows / 2 >= 8) {
    cv::Mat next;
    cv::pyrDown(images.back(), next);
    images.push_back(next);
  }
  std::vector<GradientLevel> out(images.size());
  tbb::parallel_for(std::size_t(1), images.size(), [&](std::size_t l) { out[l] = Gradients(images[l], options.min_contrast, -1); });
  finest.wait();
  out[0] = std::move(full);
  return out;
}

}  // namespace protofind
