#include "online/search/gradient_pyramid.h"

#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <thread>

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
inline __attribute__((always_inline)) void GradientRow(const short* const* gx, const short* const* gy, int cols, float min_contrast, float min_squared,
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

// Columns x0..x1-1 of one row of the 3x3 Sobel of an 8-bit plane `cols` wide, as cv::Sobel
// (ksize 3, CV_16S) gives them for the whole image (borders reflected without repeating the edge
// pixel): `up`, `mid` and `down` are the rows above, at and below (reflected at the image's first
// and last row); `v` and `d` are scratch for x1 - x0 + 2 columns; dx and dy get x1 - x0. Exact in
// 16 bits.
inline __attribute__((always_inline)) void SobelSpan(const uchar* __restrict up, const uchar* __restrict mid, const uchar* __restrict down,
                                                                 int cols, int x0, int x1, short* __restrict v, short* __restrict d, short* __restrict dx,
                                                                 short* __restrict dy) {
  const int a = std::max(0, x0 - 1), b = std::min(cols, x1 + 1);  // the columns read
  for (int x = a; x < b; ++x) {
    v[x - a] = short(up[x] + 2 * mid[x] + down[x]);  // smoothed down the column, for dx
    d[x - a] = short(down[x] - up[x]);               // differenced down the column, for dy
  }
  const int lo = std::max(x0, 1), hi = std::min(x1, cols - 1);  // columns with both neighbours
  for (int x = lo; x < hi; ++x) {
    dx[x - x0] = short(v[x + 1 - a] - v[x - 1 - a]);
    dy[x - x0] = short(d[x - 1 - a] + 2 * d[x - a] + d[x + 1 - a]);
  }
  // The first and last columns' outer neighbours are their inner ones, reflected.
  auto border = [&](int x) {
    const int left = x > 0 ? x - 1 : std::min(1, cols - 1), right = x + 1 < cols ? x + 1 : std::max(0, cols - 2);
    dx[x - x0] = short(v[right - a] - v[left - a]);
    dy[x - x0] = short(d[left - a] + 2 * d[x - a] + d[right - a]);
  };
  if (x0 == 0) border(0);
  if (x1 == cols && cols > 1) border(cols - 1);
}

// Rows y0..y1-1, columns x0..x1-1 of a level, each row from its channels' Sobel to magnitude,
// direction and bin, into the level's images (base pointers and elements per row); one call per
// tile, so that the rows' loops are dispatched once for it. `sobel` holds 2 C (x1 - x0) shorts,
// `v` and `d` x1 - x0 + 2, `scratch` 3 (x1 - x0) floats.
struct TileOutput {
  float* magnitude;
  float* direction;
  float* score_direction;  // null: none
  uchar* bins;
  std::size_t magnitude_row, direction_row, score_direction_row, bins_row;
};

struct TileScratch {
  short* sobel;
  short* v;
  short* d;
  float* scratch;
};

template <int C>
__attribute__((target_clones("avx2", "default"))) void TileRows(const uchar* const* planes, std::size_t plane_row, int cols, int rows, int x0, int x1, int y0,
                                                                int y1, float min_contrast, float min_squared, float score_squared, const TileOutput& out,
                                                                const TileScratch& work) {
  const short* gx[C];
  const short* gy[C];
  const int n = x1 - x0;
  for (int y = y0; y < y1; ++y) {
    const int above = y > 0 ? y - 1 : std::min(1, rows - 1), below = y + 1 < rows ? y + 1 : std::max(0, rows - 2);
    for (int c = 0; c < C; ++c) {
      const uchar* p = planes[c];
      short* dx = work.sobel + 2 * c * n;
      short* dy = dx + n;
      SobelSpan(p + std::size_t(above) * plane_row, p + std::size_t(y) * plane_row, p + std::size_t(below) * plane_row, cols, x0, x1, work.v, work.d, dx, dy);
      gx[c] = dx;
      gy[c] = dy;
    }
    float* score_dir = out.score_direction == nullptr ? nullptr : out.score_direction + std::size_t(y) * out.score_direction_row + 2 * std::size_t(x0);
    GradientRow<C>(gx, gy, n, min_contrast, min_squared, score_squared, work.scratch, out.magnitude + std::size_t(y) * out.magnitude_row + std::size_t(x0),
                   out.direction + std::size_t(y) * out.direction_row + 2 * std::size_t(x0), score_dir, out.bins + std::size_t(y) * out.bins_row + std::size_t(x0));
  }
}

// A lazy level's tiles: 64 columns (a cache line of bins) by 16 rows; a level made in full goes
// in bands of 16 whole rows (made in long runs of memory, a 640 x 480 level takes 0.68 ms on one
// thread, in 64-column tiles 1.1-1.2 ms).
constexpr int kLazyTileCols = 64, kTileRows = 16;

}  // namespace

// A level's gradients made tile by tile from the image's channels; the level's images are
// headers of the same pixels. Tile states: 0 not made, 1 being made, 2 made; and per row of
// tiles a bit set for each made one, for Ensure's quick test.
class GradientTiles {
 public:
  GradientTiles(const cv::Mat& image, const GradientLevel& level, float min_contrast, float score_contrast, int tile_cols)
      : level_(level),
        min_contrast_(min_contrast),
        // Magnitudes are divided by 8 so that a step of h grey levels gives about h / 2 per pixel
        // over the 3-pixel Sobel support, independent of the kernel's weights.
        min_squared_(std::max(1.f, 64.f * min_contrast * min_contrast)),
        score_squared_(std::max(1.f, 64.f * score_contrast * score_contrast)),
        cols_(image.cols),
        rows_(image.rows),
        tile_cols_(tile_cols),
        tiles_x_((image.cols + tile_cols - 1) / tile_cols),
        tiles_y_((image.rows + kTileRows - 1) / kTileRows),
        words_per_row_((tiles_x_ + 63) / 64),
        state_(new std::atomic<std::uint8_t>[std::size_t(tiles_x_) * std::size_t(tiles_y_)]),
        made_(new std::atomic<std::uint64_t>[std::size_t(words_per_row_) * std::size_t(tiles_y_)]) {
    cv::split(image, channels_);
    for (std::size_t i = 0; i < std::size_t(tiles_x_) * std::size_t(tiles_y_); ++i) state_[i].store(0, std::memory_order_relaxed);
    for (std::size_t i = 0; i < std::size_t(words_per_row_) * std::size_t(tiles_y_); ++i) made_[i].store(0, std::memory_order_relaxed);
  }

  void Ensure(int x_lo, int y_lo, int x_hi, int y_hi) const {
    const int tx0 = std::max(0, x_lo) / tile_cols_, tx1 = std::min(cols_ - 1, x_hi) / tile_cols_;
    const int ty0 = std::max(0, y_lo) / kTileRows, ty1 = std::min(rows_ - 1, y_hi) / kTileRows;
    if (x_hi < 0 || y_hi < 0 || x_lo >= cols_ || y_lo >= rows_) return;
    bool others = false;
    for (int ty = ty0; ty <= ty1; ++ty) {
      // A row of tiles all made already costs a load and a test per 64 tiles.
      bool all = true;
      for (int w = tx0 / 64; w <= tx1 / 64 && all; ++w) {
        const int lo = std::max(tx0, 64 * w) - 64 * w, hi = std::min(tx1, 64 * w + 63) - 64 * w;
        const std::uint64_t want = (hi == 63 ? ~std::uint64_t(0) : (std::uint64_t(1) << (hi + 1)) - 1) & ~((std::uint64_t(1) << lo) - 1);
        all = (made_[std::size_t(ty) * std::size_t(words_per_row_) + std::size_t(w)].load(std::memory_order_acquire) & want) == want;
      }
      if (all) continue;
      for (int tx = tx0; tx <= tx1; ++tx) others |= !TryTile(tx, ty);
    }
    // Tiles another thread was making: waited for once this thread has made what it could (two
    // threads tracking matches at one place share its tiles instead of one waiting for the other).
    if (!others) return;
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) WaitForTile(tx, ty);
  }

  bool Made(int x, int y) const {
    return State(x / tile_cols_, y / kTileRows).load(std::memory_order_acquire) == 2;
  }

  double MadeShare() const {
    std::size_t made = 0;
    for (std::size_t i = 0; i < std::size_t(tiles_x_) * std::size_t(tiles_y_); ++i) made += state_[i].load(std::memory_order_acquire) == 2;
    return double(made) / double(std::size_t(tiles_x_) * std::size_t(tiles_y_));
  }

  void EnsureAll() const {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x_ * tiles_y_, 8), [&](const tbb::blocked_range<int>& r) {
      for (int i = r.begin(); i < r.end(); ++i) {
        if (!TryTile(i % tiles_x_, i / tiles_x_)) WaitForTile(i % tiles_x_, i / tiles_x_);
      }
    });
  }

 private:
  // Makes the tile unless it is made or being made; false when another thread is making it.
  bool TryTile(int tx, int ty) const {
    std::atomic<std::uint8_t>& state = State(tx, ty);
    if (state.load(std::memory_order_acquire) == 2) return true;
    std::uint8_t expected = 0;
    if (!state.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) return expected == 2;
    Make(tx, ty);
    state.store(2, std::memory_order_release);
    made_[std::size_t(ty) * std::size_t(words_per_row_) + std::size_t(tx / 64)].fetch_or(std::uint64_t(1) << (tx % 64), std::memory_order_release);
    return true;
  }

  void WaitForTile(int tx, int ty) const {
    const std::atomic<std::uint8_t>& state = State(tx, ty);
    while (state.load(std::memory_order_acquire) != 2) std::this_thread::yield();
  }

  std::atomic<std::uint8_t>& State(int tx, int ty) const { return state_[std::size_t(ty) * std::size_t(tiles_x_) + std::size_t(tx)]; }

  // Per row: each channel's 16-bit Sobel, then per pixel the channel with the strongest gradient.
  void Make(int tx, int ty) const {
    const int x0 = tx * tile_cols_, x1 = std::min(cols_, x0 + tile_cols_), y0 = ty * kTileRows, y1 = std::min(rows_, y0 + kTileRows);
    const std::size_t n = std::size_t(x1 - x0);
    thread_local std::vector<short> shorts;
    thread_local std::vector<float> floats;
    shorts.resize(std::max(shorts.size(), 8 * n + 4));
    floats.resize(std::max(floats.size(), 3 * n));
    const TileScratch work{shorts.data(), shorts.data() + 6 * n, shorts.data() + 7 * n + 2, floats.data()};
    const uchar* planes[3];
    for (std::size_t c = 0; c < channels_.size(); ++c) planes[c] = channels_[c].ptr<uchar>(0);
    const GradientLevel& l = level_;
    const TileOutput out{const_cast<float*>(l.magnitude.ptr<float>(0)),
                         const_cast<float*>(l.direction.ptr<float>(0)),
                         l.score_direction.empty() ? nullptr : const_cast<float*>(l.score_direction.ptr<float>(0)),
                         const_cast<uchar*>(l.bins.ptr<uchar>(0)),
                         l.magnitude.step1(),
                         l.direction.step1(),
                         l.score_direction.empty() ? 0 : l.score_direction.step1(),
                         l.bins.step1()};
    const std::size_t plane_row = channels_.front().step1();
    if (channels_.size() == 3) {
      TileRows<3>(planes, plane_row, cols_, rows_, x0, x1, y0, y1, min_contrast_, min_squared_, score_squared_, out, work);
    } else {
      TileRows<1>(planes, plane_row, cols_, rows_, x0, x1, y0, y1, min_contrast_, min_squared_, score_squared_, out, work);
    }
  }

  std::vector<cv::Mat> channels_;
  GradientLevel level_;  // headers of the level's images (without tiles)
  float min_contrast_, min_squared_, score_squared_;
  int cols_, rows_, tile_cols_, tiles_x_, tiles_y_, words_per_row_;
  std::unique_ptr<std::atomic<std::uint8_t>[]> state_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> made_;  // per row of tiles, a bit per made tile
};

void GradientLevel::Ensure(int x_lo, int y_lo, int x_hi, int y_hi) const {
  if (lazy()) tiles->Ensure(x_lo, y_lo, x_hi, y_hi);
}

void GradientLevel::EnsureCovering(double x_lo, double y_lo, double x_hi, double y_hi, int margin) const {
  if (!lazy() || !(x_lo <= x_hi && y_lo <= y_hi)) return;
  // Rounded outwards (a point rounds to the pixel nearest it: within half a pixel), held inside
  // int's range for points far off the image.
  auto lo = [](double v) { return int(std::clamp(std::floor(v), -1e6, 1e6)); };
  auto hi = [](double v) { return int(std::clamp(std::ceil(v), -1e6, 1e6)); };
  Ensure(lo(x_lo) - margin, lo(y_lo) - margin, hi(x_hi) + margin, hi(y_hi) + margin);
}

void GradientLevel::EnsureAll() const {
  if (lazy()) tiles->EnsureAll();
}

double GradientLevel::MadeShare() const { return lazy() ? tiles->MadeShare() : 1.0; }

bool GradientLevel::Made(int x, int y) const {
  if (x < 0 || y < 0 || x >= bins.cols || y >= bins.rows) return false;
  return lazy() ? tiles->Made(x, y) : true;
}

namespace {

// The level's images allocated, and their tiles to make them. `score_contrast` < 0: no
// score_direction.
GradientLevel LazyGradients(const cv::Mat& image, float min_contrast, float score_contrast, int tile_cols = kLazyTileCols) {
  GradientLevel level;
  level.magnitude.create(image.size(), CV_32F);
  level.bins.create(image.size(), CV_8U);
  level.direction.create(image.size(), CV_32FC2);
  const bool own_score_direction = score_contrast >= 0 && score_contrast < min_contrast;  // else none, or `direction` itself
  if (own_score_direction) level.score_direction.create(image.size(), CV_32FC2);
  level.tiles = std::make_shared<const GradientTiles>(image, level, min_contrast, own_score_direction ? score_contrast : min_contrast, tile_cols);
  if (score_contrast >= 0 && !own_score_direction) level.score_direction = level.direction;
  return level;
}

// The level made in full, its tiles in parallel.
GradientLevel Gradients(const cv::Mat& image, float min_contrast, float score_contrast) {
  GradientLevel level = LazyGradients(image, min_contrast, score_contrast, image.cols);
  level.tiles->EnsureAll();
  level.tiles.reset();
  return level;
}

// cv::pyrDown of `image`, to the bit, in a band of rows per thread (OpenCV's runs on one thread
// here): each band's output rows from its source rows and two more on either side (the 5 x 5
// kernel's reach), so that the band's own borders are never read for the rows kept.
cv::Mat PyrDown(const cv::Mat& image) {
  const int threads = int(std::min<std::size_t>(std::size_t(tbb::this_task_arena::max_concurrency()),
                                                 tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  const cv::Size size((image.cols + 1) / 2, (image.rows + 1) / 2);
  cv::Mat out;
  if (threads <= 1 || size.height < 32) {
    cv::pyrDown(image, out, size);
    return out;
  }
  out.create(size, image.type());
  const int band_rows = (size.height + threads - 1) / threads;  // output rows
  tbb::parallel_for(0, threads, [&](int b) {
    const int r0 = std::min(size.height, b * band_rows), r1 = std::min(size.height, r0 + band_rows);
    if (r0 == r1) return;
    const int s0 = std::max(0, 2 * r0 - 2), s1 = std::min(image.rows, 2 * r1 + 2);  // s0 even: output row r is the band's r - s0 / 2
    cv::Mat band;
    cv::pyrDown(image.rowRange(s0, s1), band, cv::Size(size.width, (s1 - s0 + 1) / 2));
    band.rowRange(r0 - s0 / 2, r1 - s0 / 2).copyTo(out.rowRange(r0, r1));
  });
  return out;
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
  finest.run([&] { full = options.lazy_finest ? LazyGradients(image, options.min_contrast, options.score_contrast) : Gradients(image, options.min_contrast, options.score_contrast); });
  while (int(images.size()) < options.levels && images.back().cols / 2 >= 8 && images.back().rows / 2 >= 8) {
    images.push_back(PyrDown(images.back()));
  }
  std::vector<GradientLevel> out(images.size());
  tbb::parallel_for(std::size_t(1), images.size(), [&](std::size_t l) { out[l] = Gradients(images[l], options.min_contrast, -1); });
  finest.wait();
  out[0] = std::move(full);
  return out;
}

}  // namespace protofind
