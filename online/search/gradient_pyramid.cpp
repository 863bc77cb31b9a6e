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
}

int OrientationBin(double angle_rad) {
  double a = std::fmod(angle_rad, M_PI);
  if (a < 0) a += M_PI;
  return int(std::floor(a / (M_PI / kOrientationBins) + 0.5)) % kOrientationBins;
}

namespace {

// tan of the bin borders 11.25, 33.75, 56.25 and 78.75 degrees.
constexpr float kBinBorderTan[4] = {0.19891237f, 0.66817864f, 1.49660576f, 5.02733949f};

// One row: from the channels' Sobel responses (planar, `C` of them) to magnitude, unit
// direction and bin. Branch-free loops over plain arrays, so that they vectorise.
template <int C>
__attribute__((target_clones("avx2", "default"))) void GradientRow(const short* const* gx, const short* const* gy, int cols, float min_squared, float* __restrict scratch, float* __restrict magnitude,
                 float* __restrict direction, uchar* __restrict bins) {
  float* __restrict ux = scratch;
  float* __restrict uy = scratch + cols;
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
    const float strong = w >= min_squared ? 1.f : 0.f;
    const float inv = strong / std::max(len, 1.f);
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
    bins[x] = uchar((fu >= 0 ? right : left) * int(strong));
  }
  for (int x = 0; x < cols; ++x) {
    direction[2 * x] = ux[x];
    direction[2 * x + 1] = uy[x];
  }
}

GradientLevel Gradients(const cv::Mat& image, float min_contrast) {
  GradientLevel level;
  // 16-bit Sobel of each channel; per pixel the channel with the strongest gradient. Both by
  // bands of rows in parallel (the Sobel of a band reads the rows around it, as the whole
  // image's would).
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  const int cols = image.cols, nc = int(channels.size());
  std::vector<cv::Mat> dx(channels.size()), dy(channels.size());
  for (std::size_t c = 0; c < channels.size(); ++c) {
    dx[c].create(image.size(), CV_16S);
    dy[c].create(image.size(), CV_16S);
  }
  level.magnitude.create(image.size(), CV_32F);
  level.bins.create(image.size(), CV_8U);
  level.direction.create(image.size(), CV_32FC2);
  // Magnitudes divided by 8 so that a step of h grey levels gives about h / 2 per pixel over
  // the 3-pixel Sobel support, independent of the kernel's weights.
  const float min_squared = std::max(1.f, 64.f * min_contrast * min_contrast);
  tbb::parallel_for(tbb::blocked_range<int>(0, image.rows, 60), [&](const tbb::blocked_range<int>& rows) {
    for (std::size_t c = 0; c < channels.size(); ++c) {
      cv::Mat bx = dx[c].rowRange(rows.begin(), rows.end()), by = dy[c].rowRange(rows.begin(), rows.end());
      cv::Sobel(channels[c].rowRange(rows.begin(), rows.end()), bx, CV_16S, 1, 0, 3);
      cv::Sobel(channels[c].rowRange(rows.begin(), rows.end()), by, CV_16S, 0, 1, 3);
    }
    std::vector<float> scratch(2 * static_cast<std::size_t>(cols));
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const short* gx[3];
      const short* gy[3];
      for (int c = 0; c < nc; ++c) {
        gx[c] = dx[std::size_t(c)].ptr<short>(y);
        gy[c] = dy[std::size_t(c)].ptr<short>(y);
      }
      float* m = level.magnitude.ptr<float>(y);
      float* d = level.direction.ptr<float>(y);
      uchar* b = level.bins.ptr<uchar>(y);
      if (nc == 3) {
        GradientRow<3>(gx, gy, cols, min_squared, scratch.data(), m, d, b);
      } else {
        GradientRow<1>(gx, gy, cols, min_squared, scratch.data(), m, d, b);
      }
    }
  });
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
  finest.run([&] { full = Gradients(image, options.min_contrast); });
  while (int(images.size()) < options.levels && images.back().cols / 2 >= 8 && images.back().rows / 2 >= 8) {
    cv::Mat next;
    cv::pyrDown(images.back(), next);
    images.push_back(next);
  }
  std::vector<GradientLevel> out(images.size());
  tbb::parallel_for(std::size_t(1), images.size(), [&](std::size_t l) { out[l] = Gradients(images[l], options.min_contrast); });
  finest.wait();
  out[0] = std::move(full);
  return out;
}

}  // namespace protofind
