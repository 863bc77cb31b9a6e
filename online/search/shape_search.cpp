#include "online/search/shape_search.h"

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <immintrin.h>

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace protofind {

void SearchOptions::Check() const {
  if (!(min_score >= 0 && min_score <= 1)) throw UsageError("--min-score: must be in [0, 1]");
  if (!(greediness >= 0 && greediness <= 1)) throw UsageError("--greediness: must be in [0, 1]");
  if (num_matches < 0) throw UsageError("--num-matches: must be >= 0 (0: all)");
  if (!(max_overlap >= 0 && max_overlap <= 1)) throw UsageError("--max-overlap: must be in [0, 1]");
  if (!(min_contrast >= 0)) throw UsageError("--min-contrast: must be >= 0");
  if (levels < 0 || levels > 10) throw UsageError("--levels: must be in [0, 10]");
  if (roll_min_rad > roll_max_rad) throw UsageError("roll range: min is larger than max");
  if (candidates < 1) throw UsageError("candidates: must be >= 1");
  if (per_place < 1) throw UsageError("per-place: must be >= 1");
  if (more_places < 0) throw UsageError("--more-places: must be >= 0");
  if (place_views < 0) throw UsageError("--place-views: must be >= 0");
  for (const auto* n : {&narrow}) {
    if (n->distance_min_m > n->distance_max_m || n->distance_min_m < 0) throw UsageError("distance narrowing: min must be in [0, max]");
    if (n->max_view_angle_rad < 0) throw UsageError("view narrowing: the angle must be >= 0");
    if (n->roll_min_rad > n->roll_max_rad) throw UsageError("roll narrowing: min is larger than max");
    if (n->box && !(n->latitude_min_rad <= n->latitude_max_rad && n->longitude_min_rad <= n->longitude_max_rad)) {
      throw UsageError("longitude / latitude narrowing: min is larger than max");
    }
  }
}

SearchOptions::PoseNarrowing SearchOptions::PoseNarrowing::Within(const PoseRange& range) {
  PoseNarrowing n;
  n.box = true;
  n.longitude_min_rad = range.longitude_min_rad;
  n.longitude_max_rad = range.longitude_max_rad;
  n.latitude_min_rad = range.latitude_min_rad;
  n.latitude_max_rad = range.latitude_max_rad;
  n.distance_min_m = range.distance_min_m;
  n.distance_max_m = range.distance_max_m;
  n.roll_min_rad = range.roll_min_rad;
  n.roll_max_rad = range.roll_max_rad;
  return n;
}

nlohmann::json SearchOptions::ToJson() const {
  return {{"min_score", min_score},       {"greediness", greediness}, {"num_matches", num_matches}, {"max_overlap", max_overlap},
          {"min_contrast", min_contrast}, {"levels", levels},         {"candidates", candidates},   {"more_places", more_places},
          {"place_views", place_views},   {"min_top_radius", min_top_radius_px},                    {"max_top_scan", max_top_scan}};
}

namespace {

constexpr std::size_t kSparseFeatures = 320;

}  // namespace

SearchModels::SearchModels(const ViewPack& pack, const std::string& where) {
  const PoseRange range = PackPoseRange(pack, where);
  camera = range.camera;
  pose_range = range;
  roll_min_rad = range.roll_min_rad;
  roll_max_rad = range.roll_max_rad;
  for (const auto& pm : pack.models) {
    Model m;
    m.name = pm.name;
    m.label = pm.label;
    for (const auto& pl : pm.levels) {
      Level l;
      l.level = pl.level;
      const CameraIntrinsics k = camera.AtLevel(pl.level);
      // The views one by one in parallel (each its own, from the pack's arrays).
      l.views.resize(pl.views());
      tbb::parallel_for(std::size_t(0), pl.views(), [&](std::size_t v) {
        View& view = l.views[v];
        Eigen::Matrix4d t;
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) t(r, c) = pl.camera_from_object[16 * v + std::size_t(4 * r + c)];
        view.camera_from_object.matrix() = t;
        view.longitude_rad = float(pl.view_params[3 * v]);
        view.latitude_rad = float(pl.view_params[3 * v + 1]);
        view.distance_m = pl.view_params[3 * v + 2];
        const Eigen::Vector3d eye = view.camera_from_object.inverse().translation();
        view.direction = eye.normalized().cast<float>();
        view.log_eye_distance = float(std::log(std::max(eye.norm(), 1e-9)));
        const std::size_t n = std::size_t(pl.feature_offsets[v + 1] - pl.feature_offsets[v]);
        std::vector<float> dx(n), dy(n);
        view.features.reserve(n);
        for (std::size_t j = 0; j < n; ++j) {
          const float* f = &pl.features[6 * (pl.feature_offsets[v] + j)];
          dx[j] = float(f[0] - k.cx);
          dy[j] = float(f[1] - k.cy);
          view.features.push_back({f[2], Eigen::Vector3f(f[3], f[4], f[5])});
        }
        // An even subset for the position search while tracking (all features score the result).
        view.columns = Columns(dx, dy, view.features);
        view.radius_px = view.columns.radius;
        if (n > kSparseFeatures) view.sparse = EvenColumns(view.columns, kSparseFeatures);
      });
      m.levels.push_back(std::move(l));
    }
    for (auto& l : m.levels) {
      std::vector<float> r;
      for (const auto& v : l.views) r.push_back(v.radius_px);
      if (r.empty()) continue;
      std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
      l.median_radius_px = r[r.size() / 2];
      for (const auto& v : l.views) l.features += v.features.size();
    }
    if (!m.levels.empty()) {
      std::vector<Eigen::Vector3f> directions;
      std::vector<float> log_distances;
      for (const auto& v : m.levels.front().views) {
        directions.push_back(v.direction);
        log_distances.push_back(v.log_eye_distance);
      }
      m.finest_views = ViewIndex(std::move(directions), std::move(log_distances));
    }
    // Children: the finer level's views that name a view as their parent.
    for (std::size_t li = 0; li + 1 < m.levels.size(); ++li) {
      const auto& parents = pm.levels[li].parent;
      for (std::size_t v = 0; v < parents.size(); ++v) m.levels[li + 1].views[std::size_t(parents[v])].children.push_back(int(v));
    }
    models.push_back(std::move(m));
  }
}

namespace {

// A roll angle with its cosine and sine, worked out once for the placements that share it (a
// hill climb's dozen).
struct Roll {
  explicit Roll(double angle) : c(std::cos(angle)), s(std::sin(angle)) {}
  double c, s;
};

Eigen::Matrix3d RolledPlacementRotation(const CameraIntrinsics& k, double x, double y, const Roll& r) {
  // The smallest rotation taking z onto the ray n through (x, y), in closed form (Rodrigues with
  // axis z x n = (vx, vy, 0) and cos n_z), then the roll about z.
  const Eigen::Vector3d n = Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0).normalized();
  const double vx = -n.y(), vy = n.x(), c = n.z(), q = 1.0 / (1.0 + c);
  Eigen::Matrix3d towards;
  towards << c + vx * vx * q, vx * vy * q, vy, vx * vy * q, c + vy * vy * q, -vx, -vy, vx, c;
  Eigen::Matrix3d roll;
  roll << r.c, -r.s, 0, r.s, r.c, 0, 0, 0, 1;
  return towards * roll;
}

}  // namespace

Eigen::Matrix3d PlacementRotation(const CameraIntrinsics& k, double x, double y, double r) { return RolledPlacementRotation(k, x, y, Roll(r)); }

namespace {

// Columns for `count` features, all zero, padded to a multiple of kScoreLanes.
SearchModels::FeatureColumns ZeroColumns(std::size_t count) {
  SearchModels::FeatureColumns c;
  c.count = count;
  const std::size_t padded = (count + SearchModels::kScoreLanes - 1) / SearchModels::kScoreLanes * SearchModels::kScoreLanes;
  c.dx.assign(padded, 0.f);
  c.dy.assign(padded, 0.f);
  c.nx.assign(padded, 0.f);
  c.ny.assign(padded, 0.f);
  return c;
}

}  // namespace

SearchModels::FeatureColumns SearchModels::Columns(const std::vector<float>& dx, const std::vector<float>& dy, const std::vector<Feature>& features) {
  FeatureColumns c = ZeroColumns(features.size());
  for (std::size_t i = 0; i < c.count; ++i) {
    c.dx[i] = dx[i];
    c.dy[i] = dy[i];
    c.nx[i] = std::cos(features[i].angle);
    c.ny[i] = std::sin(features[i].angle);
    c.radius = std::max(c.radius, std::hypot(dx[i], dy[i]));
  }
  return c;
}

SearchModels::FeatureColumns SearchModels::EvenColumns(const FeatureColumns& all, std::size_t count) {
  FeatureColumns c = ZeroColumns(std::min(all.count, count));
  for (std::size_t j = 0; j < c.count; ++j) {
    const std::size_t i = EvenSubsetIndex(j, all.count, c.count);
    c.dx[j] = all.dx[i];
    c.dy[j] = all.dy[i];
    c.nx[j] = all.nx[i];
    c.ny[j] = all.ny[i];
    c.radius = std::max(c.radius, std::hypot(c.dx[j], c.dy[j]));
  }
  return c;
}

namespace {

// What ScoreAt's inner loop needs: the placement homography, the roll's cos and sin, the
// direction image and the termination bounds.
struct ScoreSetup {
  float h[9];       // row-major
  float c, s;       // cos and sin of the roll
  const GradientLevel* level;
  float made_radius = 0;  // a lazy level's pixels made already for features this far from the centre (EnsurePlaced)
  const float* direction;
  std::size_t stride;  // floats per row of the direction image
  int w, h_px;
  double stop_a, stop_b;
  bool can_stop;  // whether the bound ever exceeds 0 (min_score and greediness 0: it never does)
};

// The placement part of the setup: where the features land (x, y, r, scale on `level`).
ScoreSetup PlacementSetup(const GradientLevel& level, const CameraIntrinsics& k, double x, double y, const Roll& r, double scale) {
  // The view looks at the object centre; a match elsewhere is the same view seen by a camera
  // turned towards (x, y) and rolled by r: features move by that rotation's homography, which
  // keeps the perspective of off-centre objects right. PlaceFeature as one homography of the
  // offsets (K R diag(scale / f, scale / f, 1)), in float.
  Eigen::Matrix3d hd;
  hd << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  hd = hd * RolledPlacementRotation(k, x, y, r) * Eigen::Vector3d(scale / k.fx, scale / k.fy, 1.0).asDiagonal();
  ScoreSetup q;
  for (int i = 0; i < 9; ++i) q.h[i] = float(hd(i / 3, i % 3));
  q.c = float(r.c);
  q.s = float(r.s);
  q.level = &level;
  q.direction = level.direction.ptr<float>(0);
  q.stride = level.direction.step1();
  q.w = level.direction.cols;
  q.h_px = level.direction.rows;
  return q;
}

// The termination part, for `n` features.
void SetTermination(ScoreSetup* q, double n, double min_score, double greediness) {
  // HALCON-style termination: safe (the rest all perfect would not reach min_score) blended
  // with greedy (the rest scoring like those so far would not); in sums, the bound after m
  // features is stop_a + stop_b m.
  q->stop_a = n * (1 - greediness) * (min_score - 1);
  q->stop_b = (1 - greediness) + greediness * min_score;
  q->can_stop = q->stop_a + q->stop_b * n > 0;  // the bound's largest value (stop_a <= 0 <= stop_b); sums are >= 0
}

// The sum of eight lanes, in double, in lane order (both paths).
double LaneSum(const float* lanes) {
  double sum = 0;
  for (std::size_t l = 0; l < SearchModels::kScoreLanes; ++l) sum += double(lanes[l]);
  return sum;
}

// One lane after the other. Each feature adds |n_r . g| of its normal rotated by the roll and
// the unit image gradient at the pixel nearest to where it lands (pixels without direction hold
// (0, 0)): no trigonometry per feature. The operations are the AVX2 path's, in its order.
double ScorePlain(const SearchModels::FeatureColumns& f, const ScoreSetup& q) {
  constexpr std::size_t L = SearchModels::kScoreLanes;
  float lanes[L] = {};
  const std::size_t n = f.count, blocks = f.dx.size() / L;
  for (std::size_t b = 0; b < blocks; ++b) {
    for (std::size_t l = 0; l < L; ++l) {
      const std::size_t i = b * L + l;
      const float dx = f.dx[i], dy = f.dy[i];
      const float iz = 1.f / ((q.h[6] * dx + q.h[7] * dy) + q.h[8]);
      const float ux = ((q.h[0] * dx + q.h[1] * dy) + q.h[2]) * iz, uy = ((q.h[3] * dx + q.h[4] * dy) + q.h[5]) * iz;
      if (!(ux >= -0.5f && uy >= -0.5f)) continue;
      const int px = int(ux + 0.5f), py = int(uy + 0.5f);
      if (px < 0 || py < 0 || px >= q.w || py >= q.h_px) continue;
      const float* g = q.direction + std::size_t(py) * q.stride + 2 * std::size_t(px);
      const float rnx = q.c * f.nx[i] - q.s * f.ny[i], rny = q.s * f.nx[i] + q.c * f.ny[i];
      lanes[l] += std::abs(rnx * g[0] + rny * g[1]);
    }
    if (!q.can_stop) continue;
    const double sum = LaneSum(lanes);
    if (sum < q.stop_a + q.stop_b * double(std::min(n, (b + 1) * L))) return sum / double(n);
  }
  return LaneSum(lanes) / double(n);
}

// The same, eight features per instruction: two gathers of four pixels' gradients per block.
__attribute__((target("avx2"))) double ScoreAvx2(const SearchModels::FeatureColumns& f, const ScoreSetup& q) {
  constexpr std::size_t L = SearchModels::kScoreLanes;
  const std::size_t n = f.count, blocks = f.dx.size() / L;
  const __m256 h0 = _mm256_set1_ps(q.h[0]), h1 = _mm256_set1_ps(q.h[1]), h2 = _mm256_set1_ps(q.h[2]), h3 = _mm256_set1_ps(q.h[3]),
               h4 = _mm256_set1_ps(q.h[4]), h5 = _mm256_set1_ps(q.h[5]), h6 = _mm256_set1_ps(q.h[6]), h7 = _mm256_set1_ps(q.h[7]),
               h8 = _mm256_set1_ps(q.h[8]);
  const __m256 c = _mm256_set1_ps(q.c), s = _mm256_set1_ps(q.s), one = _mm256_set1_ps(1.f), half = _mm256_set1_ps(0.5f),
               minus_half = _mm256_set1_ps(-0.5f);
  const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  const __m256i w = _mm256_set1_epi32(q.w), h = _mm256_set1_epi32(q.h_px), minus_one = _mm256_set1_epi32(-1);
  const __m256i stride = _mm256_set1_epi32(int(q.stride));
  __m256 acc = _mm256_setzero_ps();
  alignas(32) float lanes[L];
  for (std::size_t b = 0; b < blocks; ++b) {
    const std::size_t i = b * L;
    const __m256 dx = _mm256_loadu_ps(f.dx.data() + i), dy = _mm256_loadu_ps(f.dy.data() + i);
    const __m256 iz = _mm256_div_ps(one, _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(h6, dx), _mm256_mul_ps(h7, dy)), h8));
    const __m256 ux = _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(h0, dx), _mm256_mul_ps(h1, dy)), h2), iz);
    const __m256 uy = _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(h3, dx), _mm256_mul_ps(h4, dy)), h5), iz);
    const __m256 inside = _mm256_and_ps(_mm256_cmp_ps(ux, minus_half, _CMP_GE_OQ), _mm256_cmp_ps(uy, minus_half, _CMP_GE_OQ));
    const __m256i px = _mm256_cvttps_epi32(_mm256_add_ps(ux, half)), py = _mm256_cvttps_epi32(_mm256_add_ps(uy, half));
    __m256i ok = _mm256_and_si256(_mm256_cmpgt_epi32(px, minus_one), _mm256_cmpgt_epi32(py, minus_one));
    ok = _mm256_and_si256(ok, _mm256_and_si256(_mm256_cmpgt_epi32(w, px), _mm256_cmpgt_epi32(h, py)));
    const __m256 mask = _mm256_and_ps(inside, _mm256_castsi256_ps(ok));
    const __m256i at = _mm256_add_epi32(_mm256_mullo_epi32(py, stride), _mm256_add_epi32(px, px));
    // Both components of a pixel's direction in one 8-byte element, loaded one by one (on the
    // AMD EPYC this runs on, the search 3% faster than with two 4-element gathers, which were
    // 3% faster than gathering x and y apart; the lanes masked off read the image's first pixel
    // and add 0), then sorted back into the features' lanes: lo = x0 y0 x1 y1 | x2 y2 x3 y3 and
    // hi = x4 y4 x5 y5 | x6 y6 x7 y7 give x0 x1 x4 x5 | x2 x3 x6 x7, whose middle pairs change places.
    alignas(32) std::int32_t index[L];
    _mm256_store_si256(reinterpret_cast<__m256i*>(index), _mm256_and_si256(at, _mm256_castps_si256(mask)));
    auto pair = [&](std::size_t l) { return _mm_castsi128_pd(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(q.direction + index[l]))); };
    const __m256 lo = _mm256_castpd_ps(_mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_unpacklo_pd(pair(0), pair(1))), _mm_unpacklo_pd(pair(2), pair(3)), 1));
    const __m256 hi = _mm256_castpd_ps(_mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_unpacklo_pd(pair(4), pair(5))), _mm_unpacklo_pd(pair(6), pair(7)), 1));
    const __m256 gx = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(lo, hi, _MM_SHUFFLE(2, 0, 2, 0))), _MM_SHUFFLE(3, 1, 2, 0)));
    const __m256 gy = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(lo, hi, _MM_SHUFFLE(3, 1, 3, 1))), _MM_SHUFFLE(3, 1, 2, 0)));
    const __m256 nx = _mm256_loadu_ps(f.nx.data() + i), ny = _mm256_loadu_ps(f.ny.data() + i);
    const __m256 rnx = _mm256_sub_ps(_mm256_mul_ps(c, nx), _mm256_mul_ps(s, ny)), rny = _mm256_add_ps(_mm256_mul_ps(s, nx), _mm256_mul_ps(c, ny));
    const __m256 v = _mm256_and_ps(_mm256_add_ps(_mm256_mul_ps(rnx, gx), _mm256_mul_ps(rny, gy)), abs_mask);
    acc = _mm256_add_ps(acc, _mm256_and_ps(v, mask));
    if (!q.can_stop) continue;
    const double bound = q.stop_a + q.stop_b * double(std::min(n, i + L));
    // The lanes' sum in float first, three additions (the lanes are >= 0: each at most 2^-24
    // off, relatively): well above the bound, the exact sum is above it too, and the test below,
    // the plain path's, would not stop.
    const __m128 four = _mm_add_ps(_mm256_castps256_ps128(acc), _mm256_extractf128_ps(acc, 1));
    const __m128 two = _mm_add_ps(four, _mm_movehl_ps(four, four));
    const float approx = _mm_cvtss_f32(_mm_add_ss(two, _mm_shuffle_ps(two, two, 1)));
    if (double(approx) > bound * (1 + 1e-5)) continue;
    _mm256_store_ps(lanes, acc);
    const double sum = LaneSum(lanes);
    if (sum < bound) return sum / double(n);
  }
  _mm256_store_ps(lanes, acc);
  return LaneSum(lanes) / double(n);
}

// For a lazily made level (GradientLevel::Ensure), the pixels that features within `radius` of
// the centre land on under the placement `q`: the square of that half-width through its
// homography (lines stay lines), or all of them if part of the square lies behind the camera.
void EnsurePlaced(const ScoreSetup& q, float radius) {
  if (!q.level->lazy() || radius <= q.made_radius) return;
  float x_lo = 1e30f, x_hi = -1e30f, y_lo = 1e30f, y_hi = -1e30f;
  for (const float dx : {-radius, radius})
    for (const float dy : {-radius, radius}) {
      const float z = (q.h[6] * dx + q.h[7] * dy) + q.h[8];
      if (!(z > 0)) {
        q.level->EnsureAll();
        return;
      }
      const float iz = 1.f / z;
      const float ux = ((q.h[0] * dx + q.h[1] * dy) + q.h[2]) * iz, uy = ((q.h[3] * dx + q.h[4] * dy) + q.h[5]) * iz;
      x_lo = std::min(x_lo, ux);
      x_hi = std::max(x_hi, ux);
      y_lo = std::min(y_lo, uy);
      y_hi = std::max(y_hi, uy);
    }
  q.level->EnsureCovering(x_lo, y_lo, x_hi, y_hi, 1);
}

// ScoreAt at a placement already set up (PlacementSetup), which several views can share; with
// AVX2 where the processor has it and `simd` is true.
double ScoreWith(const SearchModels::FeatureColumns& features, ScoreSetup q, double min_score, double greediness, bool simd = true) {
  if (features.count == 0) return 0;
  EnsurePlaced(q, features.radius);
  static const bool avx2 = __builtin_cpu_supports("avx2");
  SetTermination(&q, double(features.count), min_score, greediness);
  return simd && avx2 ? ScoreAvx2(features, q) : ScorePlain(features, q);
}

}  // namespace

double ScoreAt(const SearchModels::FeatureColumns& features, const GradientLevel& level, const CameraIntrinsics& k, double x, double y, double r,
               double scale, double min_score, double greediness) {
  return ScoreWith(features, PlacementSetup(level, k, x, y, Roll(r), scale), min_score, greediness);
}

double ScoreAtWithoutSimd(const SearchModels::FeatureColumns& features, const GradientLevel& level, const CameraIntrinsics& k, double x, double y,
                          double r, double scale, double min_score, double greediness) {
  return ScoreWith(features, PlacementSetup(level, k, x, y, Roll(r), scale), min_score, greediness, false);
}

namespace {

// Of the 16 scan scores at `at` (a row of stride `stride`, with the rows above and below and a
// column either side inside), a bit for each that is at least `threshold`, above its four
// neighbours before it in raster order and at least its four after it: the scan's peaks as the
// one-by-one test finds them away from the borders.
__attribute__((target("avx2"))) inline __m256i AtLeast16(__m256i v, __m256i other) { return _mm256_cmpeq_epi16(_mm256_max_epu16(v, other), v); }
__attribute__((target("avx2"))) inline __m256i Above16(__m256i v, __m256i other) {
  return _mm256_andnot_si256(_mm256_cmpeq_epi16(_mm256_max_epu16(other, v), other), _mm256_set1_epi16(-1));
}
__attribute__((target("avx2"))) inline __m256i Load16(const std::uint16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
__attribute__((target("avx2"))) unsigned PeakMask16(const std::uint16_t* at, std::size_t stride, int threshold) {
  const std::ptrdiff_t s = std::ptrdiff_t(stride);
  const __m256i v = Load16(at);
  __m256i m = AtLeast16(v, _mm256_set1_epi16(short(std::uint16_t(std::clamp(threshold, 0, 65535)))));
  m = _mm256_and_si256(m, _mm256_and_si256(_mm256_and_si256(Above16(v, Load16(at - s - 1)), Above16(v, Load16(at - s))),
                                           _mm256_and_si256(Above16(v, Load16(at - s + 1)), Above16(v, Load16(at - 1)))));
  m = _mm256_and_si256(m, _mm256_and_si256(_mm256_and_si256(AtLeast16(v, Load16(at + 1)), AtLeast16(v, Load16(at + s - 1))),
                                           _mm256_and_si256(AtLeast16(v, Load16(at + s)), AtLeast16(v, Load16(at + s + 1)))));
  // Lanes to bytes (per 128-bit half: lanes 0-7 to bytes 0-7, lanes 8-15 to bytes 16-23), a bit each.
  const unsigned bytes = unsigned(_mm256_movemask_epi8(_mm256_packs_epi16(m, _mm256_setzero_si256())));
  return (bytes & 0xffu) | ((bytes >> 8) & 0xff00u);
}

}  // namespace

void ScanPeaks(const std::uint16_t* score, std::size_t stride, int cols, int rows, int x_lo, int x_hi, int y_lo, int y_hi, int threshold, bool simd,
               std::vector<std::pair<int, int>>* out) {
  out->clear();
  static const bool avx2 = __builtin_cpu_supports("avx2");
  auto check = [&](int x, int y) {
    const int v = score[std::size_t(y) * stride + std::size_t(x)];
    if (v < threshold) return;
    bool peak = true;
    for (int dy = -1; dy <= 1 && peak; ++dy)
      for (int dx = -1; dx <= 1 && peak; ++dx) {
        const int u = x + dx, q = y + dy;
        if ((dx || dy) && u >= 0 && q >= 0 && u < cols && q < rows) {
          const int other = score[std::size_t(q) * stride + std::size_t(u)];
          peak = other < v || (other == v && (q > y || (q == y && u > x)));
        }
      }
    if (peak) out->emplace_back(x, y);
  };
  const int inner_lo = std::max(x_lo, 1), inner_hi = std::min(x_hi, cols - 1);
  for (int y = y_lo; y < y_hi; ++y) {
    int x = x_lo;
    if (simd && avx2 && y >= 1 && y + 1 < rows) {
      for (; x < inner_lo; ++x) check(x, y);
      for (; x + 16 <= inner_hi; x += 16) {
        for (unsigned m = PeakMask16(score + std::size_t(y) * stride + std::size_t(x), stride, threshold); m; m &= m - 1) out->emplace_back(x + __builtin_ctz(m), y);
      }
    }
    for (; x < x_hi; ++x) check(x, y);
  }
}

namespace {

// Response maps of the top level (LINE-2D): orientations spread over a 3x3 neighbourhood, then
// per model orientation bin the best |cos| (x kResponseScale) any spread orientation gives,
// padded by `margin` zeros on every side (even, so that the phases below line up). Each map is
// kept as its four phases (even/odd rows x even/odd columns, "linearised" as in LINE-2D), so
// that a scan over every second position reads contiguous memory.
struct ResponseMaps {
  int margin = 0, width = 0, height = 0;  // of the level
  int phase_cols = 0, phase_rows = 0;     // of one phase image
  std::vector<uchar> phases;              // [orientation][row phase][column phase][phase_rows][phase_cols]
  int padded_cols = 0, padded_rows = 0;   // of the plain (not split) maps
  std::vector<uchar> plain;               // [orientation][padded_rows][padded_cols], for single positions
  const uchar* Phase(int orientation, int row_phase, int col_phase) const {
    return phases.data() + std::size_t(((orientation * 2 + row_phase) * 2 + col_phase)) * std::size_t(phase_rows * phase_cols);
  }
  // The response of orientation bin `o` at level pixel (x, y) (may lie in the margin).
  int At(int o, int x, int y) const { return plain[Offset(o, x, y)]; }
  // Index into `plain` of orientation o at level pixel (x, y); a pixel further is +1, a row +padded_cols.
  std::size_t Offset(int o, int x, int y) const { return std::size_t((o * padded_rows + y + margin) * padded_cols + x + margin); }
};

ResponseMaps MakeResponseMaps(const GradientLevel& level, int margin) {
  level.EnsureAll();  // a scan on level 0 reads all of it
  ResponseMaps r;
  r.margin = margin + (margin & 1);
  r.width = level.bins.cols;
  r.height = level.bins.rows;
  const int w = r.width, h = r.height;
  // Spread: OR over the 3x3 neighbourhood, rows then columns.
  cv::Mat across(h, w, CV_8U), spread(h, w, CV_8U);
  for (int y = 0; y < h; ++y) {
    const uchar* s = level.bins.ptr<uchar>(y);
    uchar* d = across.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) d[x] = uchar(s[x] | (x > 0 ? s[x - 1] : 0) | (x + 1 < w ? s[x + 1] : 0));
  }
  for (int y = 0; y < h; ++y) {
    const uchar* up = across.ptr<uchar>(std::max(0, y - 1));
    const uchar* mid = across.ptr<uchar>(y);
    const uchar* down = across.ptr<uchar>(std::min(h - 1, y + 1));
    uchar* d = spread.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) d[x] = uchar(up[x] | mid[x] | down[x]);
  }
  // |cos| of 0, 22.5, 45, 67.5, 90 degrees, x kResponseScale: small enough that 16-bit sums
  // hold thousands of features.
  static const uchar kSimilarity[5] = {25, 23, 18, 10, 0};
  const int pw = w + 2 * r.margin, ph = h + 2 * r.margin;
  r.phase_cols = (pw + 1) / 2;
  r.phase_rows = (ph + 1) / 2;
  // One row more at the end: the scan reads whole rows of a phase from a column offset (the
  // columns it reads past a row's end are never used).
  r.phases.assign(std::size_t(kOrientationBins * 4 * r.phase_rows * r.phase_cols + r.phase_cols), 0);
  r.padded_cols = pw;
  r.padded_rows = ph;
  r.plain.assign(std::size_t(kOrientationBins * ph * pw), 0);
  tbb::parallel_for(0, kOrientationBins, [&](int o) {
    uchar lut[256];
    for (int bits = 0; bits < 256; ++bits) {
      uchar best = 0;
      for (int b = 0; b < kOrientationBins; ++b) {
        if (!(bits & (1 << b))) continue;
        const int d = std::min(std::abs(o - b), kOrientationBins - std::abs(o - b));
        best = std::max(best, kSimilarity[d]);
      }
      lut[bits] = best;
    }
    for (int y = 0; y < h; ++y) {
      const uchar* s = spread.ptr<uchar>(y);
      const int v = y + r.margin;
      for (int cp = 0; cp < 2; ++cp) {
        uchar* d = const_cast<uchar*>(r.Phase(o, v & 1, cp)) + std::size_t((v >> 1) * r.phase_cols);
        // Columns u = x + margin with u & 1 == cp, at u >> 1.
        for (int x = (cp + r.margin) & 1; x < w; x += 2) d[(x + r.margin) >> 1] = lut[s[x]];
      }
      uchar* plain = r.plain.data() + r.Offset(o, 0, y);
      for (int x = 0; x < w; ++x) plain[x] = lut[s[x]];
    }
  });
  return r;
}

constexpr double kResponseScale = 25.0;
constexpr int kPool = 4;  // top-level samples placed and scored exactly per candidate tracked
constexpr double kTrackFloor = 0.7;  // x min_score: the exact sample score a candidate needs to be tracked
constexpr std::size_t kGroup = 10;  // features whose responses (<= 25 each) an 8-bit sum holds
constexpr std::size_t kMaxScanFeatures = 2600;  // features whose responses a 16-bit score holds
constexpr std::size_t kPlaceViews = 4;  // views a place's search over all views adds at most (PlaceViews)

// The scan's inner loop: score[i] = the sum over the features of runs[f][i], for i in [begin,
// end) (a feature's run is its responses at every position of the region, one stretch of memory:
// see the scan). The features are summed in groups of kGroup in 8 bits (at most 250), each group
// then added in 16 bits; with AVX2, 32 positions at a time, a group's sum kept in a register
// (the group's sums are never stored: the pitcher's and teapot's scans, a wide pack's 2,000
// top-level views, an eighth faster than adding each feature's run to stored 8-bit sums). The
// same sums either way.
void ScanSumsPlain(const uchar* const* runs, std::size_t count, std::size_t begin, std::size_t end, std::uint16_t* score) {
  for (std::size_t i = begin; i < end; ++i) {
    std::uint16_t sum = 0;
    for (std::size_t g0 = 0; g0 < count; g0 += kGroup) {
      uchar part = 0;
      for (std::size_t f = g0; f < std::min(count, g0 + kGroup); ++f) part = uchar(part + runs[f][i]);
      sum = std::uint16_t(sum + part);
    }
    score[i] = sum;
  }
}
// ScanSumsAvx2's 32 positions from i.
__attribute__((target("avx2"))) inline void ScanBlockAvx2(const uchar* const* runs, std::size_t count, std::size_t i, std::uint16_t* score) {
  __m256i lo = _mm256_setzero_si256(), hi = _mm256_setzero_si256();
  for (std::size_t g0 = 0; g0 < count; g0 += kGroup) {
    const std::size_t g1 = std::min(count, g0 + kGroup);
    __m256i part = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(runs[g0] + i));
    for (std::size_t f = g0 + 1; f < g1; ++f) part = _mm256_add_epi8(part, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(runs[f] + i)));
    lo = _mm256_add_epi16(lo, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(part)));
    hi = _mm256_add_epi16(hi, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(part, 1)));
  }
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(score + i), lo);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(score + i + 16), hi);
}
__attribute__((target("avx2"))) void ScanSumsAvx2(const uchar* const* runs, std::size_t count, std::size_t begin, std::size_t end, std::uint16_t* score) {
  if (end - begin < 32) {
    ScanSumsPlain(runs, count, begin, end, score);
    return;
  }
  std::size_t i = begin;
  for (; i + 32 <= end; i += 32) ScanBlockAvx2(runs, count, i, score);
  // The last positions as the block that ends with them (the sums are set, not added, so the
  // positions it repeats come out the same): the plain loop over them took as long as the rest.
  if (i < end) ScanBlockAvx2(runs, count, end - 32, score);
}

}  // namespace

void ScanSums(const unsigned char* const* runs, std::size_t count, std::size_t begin, std::size_t end, std::uint16_t* score, bool simd) {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  (simd && avx2 ? ScanSumsAvx2 : ScanSumsPlain)(runs, count, begin, end, score);
}

namespace {

// A view's features on the top level at rotation r: orientation bin and whole-pixel offset.
struct Placed {
  int orientation, dx, dy;
};
// std::lround without the call: the whole part and what is left, both exact (offsets of a few
// hundred pixels; far inside long long).
int RoundHalfAway(double v) {
  const double t = double(static_cast<long long>(v));
  const double f = v - t;
  return int(t) + (f >= 0.5) - (f <= -0.5);
}
void PlaceOnTop(const SearchModels::View& view, double r, std::vector<Placed>* placed) {
  const double c = std::cos(r), s = std::sin(r);
  placed->resize(view.features.size());
  for (std::size_t i = 0; i < view.features.size(); ++i) {
    const float dx = view.columns.dx[i], dy = view.columns.dy[i];
    (*placed)[i] = {OrientationBin(view.features[i].angle + r), RoundHalfAway(c * dx - s * dy), RoundHalfAway(s * dx + c * dy)};
  }
}

struct Candidate {
  double score = 0;
  int view = 0;
  double x = 0, y = 0, r = 0;
};

// The scan's candidates best first: by score, equal scores in the scan's order (view, rotation,
// row, column), as a stable sort of them in that order gives them; but sorted only as far as
// they are read (a frame's scan of a pack with thousands of top-level views yields 10^5 of them,
// and the choice of the few hundred to sample reads a few thousand; a full sort took 10 ms).
class BestFirst {
 public:
  explicit BestFirst(std::vector<Candidate> c) : c_(std::move(c)) {}
  std::size_t size() const { return c_.size(); }
  // Stays valid while later ones are read (only the unsorted rest is reordered).
  const Candidate& operator[](std::size_t i) {
    if (i >= sorted_) {
      const std::size_t upto = std::min(c_.size(), std::max({i + 1, 4 * sorted_, std::size_t(2048)}));
      const auto from = c_.begin() + std::ptrdiff_t(sorted_), to = c_.begin() + std::ptrdiff_t(upto);
      if (to != c_.end()) std::nth_element(from, to, c_.end(), Before);
      std::sort(from, to, Before);
      sorted_ = upto;
    }
    return c_[i];
  }

 private:
  static bool Before(const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.view != b.view) return a.view < b.view;
    if (a.r != b.r) return a.r < b.r;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  }
  std::vector<Candidate> c_;
  std::size_t sorted_ = 0;
};

// Candidates closer than a quarter of their view's radius (at least 1 px) are at one place.
double PlaceRadius(float view_radius_px) { return 0.25 * std::max(4.0f, view_radius_px); }
// (Squared: the selection compares each candidate with the kept ones around it, thousands of
// times a frame.)
bool SamePlace(const Candidate& a, const Candidate& b, float view_radius_px) {
  const double dx = a.x - b.x, dy = a.y - b.y, r = PlaceRadius(view_radius_px);
  return dx * dx + dy * dy < r * r;
}

// Per pixel of the top level (w x h), how many of the candidates added lie at its place
// (SamePlace, with the added one's view radius): the count SamePlace would give a candidate at
// that pixel, read in one look-up. The candidates the selection reads lie on whole pixels of the
// top level (the scan's positions, the samples' best pixels); one elsewhere would be counted at
// the pixel nearest to it inside the image.
class PlaceCounts {
 public:
  PlaceCounts(int w, int h) : w_(std::max(1, w)), h_(std::max(1, h)), count_(std::size_t(w_) * std::size_t(h_), 0) {}
  int At(const Candidate& c) const {
    const int x = std::clamp(int(std::lround(std::clamp(c.x, -1e6, 1e6))), 0, w_ - 1), y = std::clamp(int(std::lround(std::clamp(c.y, -1e6, 1e6))), 0, h_ - 1);
    return count_[std::size_t(y) * std::size_t(w_) + std::size_t(x)];
  }
  void Add(const Candidate& k, float view_radius_px) {
    const double r = PlaceRadius(view_radius_px);
    const int x0 = std::max(0, int(std::floor(k.x - r))), x1 = std::min(w_ - 1, int(std::ceil(k.x + r)));
    const int y0 = std::max(0, int(std::floor(k.y - r))), y1 = std::min(h_ - 1, int(std::ceil(k.y + r)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Candidate at{0, 0, double(x), double(y), 0};
        count_[std::size_t(y) * std::size_t(w_) + std::size_t(x)] += SamePlace(at, k, view_radius_px);
      }
  }

 private:
  int w_, h_;
  std::vector<int> count_;
};

// At the place of `at` (top-level pixels, its rotation), every top-level view (those `allowed`,
// when given) scored exactly as the samples are: its features scaled by 2 on the next finer level
// `fine`, best of the four pixels the place covers there. Returns the kPlaceViews best that score
// more than `bar` (at least `floor`), best first, placed at `at`. At a coarse top level a
// partly hidden object is a few pixels across, and the samples the spread scores give its place
// are often views far from its own (40-60 degrees off, at another distance) scoring 0.5-0.6
// where its own view scores 0.7; over all views, its own or a near one ranks in the first ten.
std::vector<Candidate> PlaceViews(const SearchModels::Level& top, const std::vector<char>* allowed, const GradientLevel& fine, const CameraIntrinsics& k_fine,
                                  const Candidate& at, double bar, double floor, double greediness) {
  std::vector<Candidate> out;
  const double need = std::max(bar, floor);
  // The four pixels' placements set up once for all the views (with the teapot's 2,111
  // top-level views, setting them up for each view took 6 ms of a frame's search).
  // On a lazy level, the pixels every view may read made once for the four.
  float radius = 0;
  for (const auto& view : top.views) radius = std::max(radius, view.columns.radius);
  ScoreSetup pixels[4];
  const Roll roll(at.r);
  for (int ey = 0; ey <= 1; ++ey)
    for (int ex = 0; ex <= 1; ++ex) {
      ScoreSetup& q = pixels[2 * ey + ex];
      q = PlacementSetup(fine, k_fine, 2 * at.x + ex, 2 * at.y + ey, roll, 2.0);
      EnsurePlaced(q, radius);
      q.made_radius = radius;
    }
  for (std::size_t vi = 0; vi < top.views.size(); ++vi) {
    const auto& view = top.views[vi];
    if (view.features.empty() || (allowed && !(*allowed)[vi])) continue;
    double best = -1;
    for (const ScoreSetup& q : pixels) best = std::max(best, ScoreWith(view.columns, q, need, greediness));
    if (best > bar && best >= floor) out.push_back({best, int(vi), at.x, at.y, at.r});
  }
  std::stable_sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  if (out.size() > kPlaceViews) out.resize(kPlaceViews);
  return out;
}

// Whether a view lies inside the search-time narrowing of distance and viewing direction.
bool ViewAllowed(const SearchModels::View& view, const SearchOptions::PoseNarrowing& o) {
  if (o.distance_max_m > 0 && (view.distance_m < o.distance_min_m || view.distance_m > o.distance_max_m)) return false;
  if (o.max_view_angle_rad > 0) {
    if (view.direction.cast<double>().dot(o.view_direction) < std::cos(o.max_view_angle_rad)) return false;
  }
  if (o.box) {
    // A hair of slack: the pack's parameters are stored as floats here, a range's ends are exact.
    constexpr double kSlack = 1e-5;
    if (view.latitude_rad < o.latitude_min_rad - kSlack || view.latitude_rad > o.latitude_max_rad + kSlack) return false;
    const double span = o.longitude_max_rad - o.longitude_min_rad;
    if (span < 2 * M_PI - kSlack) {
      double from_min = std::fmod(double(view.longitude_rad) - o.longitude_min_rad + kSlack, 2 * M_PI);
      if (from_min < 0) from_min += 2 * M_PI;
      if (from_min > span + 2 * kSlack) return false;
    }
  }
  return true;
}

// The best placement of `features` near (x0, y0) at rotation r: a hill climb over pixels from
// the 3x3 around (x0, y0), moving to the best neighbour until the centre is best, at most two
// pixels away.
Candidate ClimbPlacement(const SearchModels::FeatureColumns& features, const GradientLevel& g, const CameraIntrinsics& k, double x0, double y0,
                         double r, double scale, const SearchOptions& o) {
  constexpr int kReach = 2, kSide = 2 * kReach + 3;  // scores memoised on a (2 reach + 3)^2 grid
  double memo[kSide * kSide];
  std::fill(std::begin(memo), std::end(memo), -2.0);
  const Roll roll(r);
  auto score = [&](int dx, int dy) {
    double& m = memo[(dy + kReach + 1) * kSide + dx + kReach + 1];
    if (m < -1) m = ScoreWith(features, PlacementSetup(g, k, x0 + dx, y0 + dy, roll, scale), o.min_score * 0.9, o.greediness);
    return m;
  };
  int cx = 0, cy = 0;
  for (;;) {
    int bx = cx, by = cy;
    double best = score(cx, cy);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const double v = score(cx + dx, cy + dy);
        if (v > best) {
          best = v;
          bx = cx + dx;
          by = cy + dy;
        }
      }
    if ((bx == cx && by == cy) || std::abs(bx) > kReach || std::abs(by) > kReach) return {best, 0, x0 + bx, y0 + by, r};
    cx = bx;
    cy = by;
  }
}

// ClimbPlacement at rotation r and its two neighbouring steps (those inside [roll_lo, roll_hi]),
// each result handed to `visit`.
template <class Visit>
void ClimbNearbyRolls(const SearchModels::FeatureColumns& features, const GradientLevel& g, const CameraIntrinsics& k, double x0, double y0,
                      double r, double step, double scale, const SearchOptions& o, double roll_lo, double roll_hi, Visit visit) {
  for (int t = -1; t <= 1; ++t) {
    const double rt = r + t * step;
    if (t && (rt < roll_lo - 1e-9 || rt > roll_hi + 1e-9)) continue;
    visit(ClimbPlacement(features, g, k, x0, y0, rt, scale, o));
  }
}

// Tracks a candidate from the top stored level down to the finest stored level; rotations stay
// inside [roll_lo, roll_hi].
Candidate Track(const SearchModels::Model& m, const CameraIntrinsics& camera, const std::vector<GradientLevel>& pyramid, Candidate c,
                const SearchOptions& o, const std::vector<std::vector<char>>* allowed, int top_index, double roll_lo, double roll_hi) {
  // Down the stored levels, through the view hierarchy.
  for (int li = top_index - 1; li >= 0; --li) {
    const auto& level = m.levels[std::size_t(li)];
    const auto& parent = m.levels[std::size_t(li + 1)].views[std::size_t(c.view)];
    const GradientLevel& g = pyramid[std::size_t(level.level)];
    const CameraIntrinsics k = camera.AtLevel(level.level);
    const double x0 = std::round(2 * c.x + 0.5), y0 = std::round(2 * c.y + 0.5);
    Candidate best = c;
    best.score = -1;
    for (int v : parent.children) {
      if (allowed && !(*allowed)[std::size_t(li)][std::size_t(v)]) continue;
      const auto& view = level.views[std::size_t(v)];
      const double step = 1.0 / std::max(2.0f, view.radius_px);
      ClimbNearbyRolls(view.Sparse(), g, k, x0, y0, c.r, step, 1.0, o, roll_lo, roll_hi, [&](Candidate p) {
        p.view = v;
        if (p.score > best.score) best = p;
      });
    }
    if (best.score < 0) return {-1, 0, 0, 0, 0};  // a view with no children: the hierarchy ends
    // The placement found with the subset, scored with all of the view's features.
    best.score = ScoreAt(level.views[std::size_t(best.view)].columns, g, k, best.x, best.y, best.r, 1.0, 0.0, 0.0);
    // As in HALCON, min_score holds on every level (with a margin: coarse levels score a little
    // differently); a candidate under it goes no further.
    if (best.score < 0.9 * o.min_score) return {-1, 0, 0, 0, 0};
    c = best;
  }
  return c;
}

// The views of the finest stored level nearest to `view`: the kRelatives with the smallest
// angle between viewing directions among those within 10% of its distance.
constexpr std::size_t kRelatives = 12;
std::vector<int> Relatives(const SearchModels::Model& m, int view) {
  const auto& views = m.levels.front().views;
  const auto& me = views[std::size_t(view)];
  std::vector<std::pair<float, int>> near;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (int(v) == view || std::abs(views[v].distance_m - me.distance_m) > 0.1 * me.distance_m) continue;
    near.push_back({-views[v].direction.dot(me.direction), int(v)});
  }
  const std::size_t keep = std::min(kRelatives, near.size());
  std::partial_sort(near.begin(), near.begin() + long(keep), near.end());
  std::vector<int> out;
  for (std::size_t i = 0; i < keep; ++i) out.push_back(near[i].second);
  return out;
}

// A match on the finest stored level against the views related to its own: each placed near it
// by a hill climb and scored with all its features; the best one (the match itself unless
// another scores higher). Neighbouring views often score alike on the coarser levels, and the
// one tracked down is not always the one that fits best.
Candidate BestRelative(const SearchModels::Model& m, const CameraIntrinsics& camera, const std::vector<GradientLevel>& pyramid, const Candidate& c,
                       const SearchOptions& o, const std::vector<char>* allowed, double roll_lo, double roll_hi) {
  const auto& level = m.levels.front();
  const GradientLevel& g = pyramid[std::size_t(level.level)];
  const CameraIntrinsics k = camera.AtLevel(level.level);
  std::vector<int> views = Relatives(m, c.view);
  views.insert(views.begin(), c.view);
  // Each view's climbs in parallel (the place's search is one task of a few), each view's best
  // kept, then the best of them in the views' order: the first of equal scores, as one loop.
  std::vector<Candidate> best_of(views.size(), Candidate{-1, 0, 0, 0, 0});
  tbb::parallel_for(std::size_t(0), views.size(), [&](std::size_t i) {
    const int v = views[i];
    if (allowed && !(*allowed)[std::size_t(v)]) return;
    const auto& view = level.views[std::size_t(v)];
    const double step = 1.0 / std::max(2.0f, view.radius_px);
    ClimbNearbyRolls(view.Sparse(), g, k, c.x, c.y, c.r, step, 1.0, o, roll_lo, roll_hi, [&](Candidate p) {
      p.view = v;
      p.score = ScoreAt(view.columns, g, k, p.x, p.y, p.r, 1.0, 0.0, 0.0);
      if (p.score > best_of[i].score) best_of[i] = p;
    });
  });
  Candidate best = c;
  for (const Candidate& p : best_of) {
    if (p.score > best.score) best = p;
  }
  return best;
}

// Below the finest stored level: the view's features, scaled up, place the match more finely
// on each finer pyramid level; its score stays the one of the finest stored level, where the
// features belong.
Candidate PlaceBelowFinest(const SearchModels::Model& m, const CameraIntrinsics& camera, const std::vector<GradientLevel>& pyramid, Candidate c,
                           const SearchOptions& o, double roll_lo, double roll_hi) {
  const int finest = m.levels.front().level;
  const double stored_score = c.score;
  const auto& view = m.levels.front().views[std::size_t(c.view)];
  for (int l = finest - 1; l >= 0; --l) {
    const GradientLevel& g = pyramid[std::size_t(l)];
    const CameraIntrinsics k = camera.AtLevel(l);
    const double scale = std::pow(2.0, finest - l);
    const double x0 = std::round(2 * c.x + 0.5), y0 = std::round(2 * c.y + 0.5);
    const double step = 1.0 / std::max(2.0, view.radius_px * scale);
    Candidate best = c;
    best.score = -1;
    ClimbNearbyRolls(view.Sparse(), g, k, x0, y0, c.r, step, scale, o, roll_lo, roll_hi, [&](Candidate p) {
      p.view = c.view;
      if (p.score > best.score) best = p;
    });
    c = best;
  }
  c.score = stored_score;
  return c;
}

}  // namespace

std::vector<Match> Search(const SearchModels& models, const std::vector<GradientLevel>& pyramid, const SearchOptions& o) {
  o.Check();
  std::vector<Match> out;
  const bool roll_given = o.roll_min_rad != 0 || o.roll_max_rad != 0;
  for (std::size_t mi = 0; mi < models.models.size(); ++mi) {
    const auto& m = models.models[mi];
    const SearchOptions::PoseNarrowing& nw = mi < o.per_model.size() && o.per_model[mi].active() ? o.per_model[mi] : o.narrow;
    double roll_lo = roll_given ? o.roll_min_rad : models.roll_min_rad, roll_hi = roll_given ? o.roll_max_rad : models.roll_max_rad;
    if (nw.roll_min_rad != 0 || nw.roll_max_rad != 0) {  // narrows, never widens
      roll_lo = std::max(roll_lo, nw.roll_min_rad);
      roll_hi = std::min(roll_hi, nw.roll_max_rad);
      if (roll_lo > roll_hi) continue;
    }
    // The scan starts on the coarsest stored level where the object still has some size: on a
    // coarser one a far object is a few pixels and every textured place scores like it.
    // But not where scanning every view at every position would cost more than
    // `max_top_scan` feature additions.
    int top_index = int(m.levels.size()) - 1;
    auto scan_cost = [&](int li) {
      const auto& l = m.levels[std::size_t(li)];
      const auto& g = pyramid[std::size_t(std::min<std::size_t>(std::size_t(l.level), pyramid.size() - 1))];
      return double(l.features) * double(g.bins.cols) * double(g.bins.rows);
    };
    while (top_index > 0 && m.levels[std::size_t(top_index)].median_radius_px < o.min_top_radius_px && scan_cost(top_index - 1) <= o.max_top_scan) {
      top_index--;
    }
    const auto& top = m.levels[std::size_t(top_index)];
    if (std::size_t(top.level) >= pyramid.size()) {
      throw InputError("search: the image is too small for the pack's pyramid level " + std::to_string(top.level));
    }
    const GradientLevel& g = pyramid[std::size_t(top.level)];
    float radius = 0;
    for (const auto& v : top.views) radius = std::max(radius, v.radius_px);
    const ResponseMaps maps = MakeResponseMaps(g, int(std::ceil(radius)) + 2);
    const int w = maps.width, h = maps.height;
    // The top-level scan: every view, every rotation step, every position.
    std::vector<std::vector<Candidate>> per_view(top.views.size());
    // The narrowed region in top-level pixels (rows and columns of the score image).
    int x_lo = 0, x_hi = w, y_lo = 0, y_hi = h;
    if (!nw.region.empty()) {
      const double f = std::pow(0.5, top.level);
      x_lo = std::clamp(int(std::floor(nw.region.x * f)), 0, w);
      x_hi = std::clamp(int(std::ceil((nw.region.x + nw.region.width) * f)) + 1, x_lo, w);
      y_lo = std::clamp(int(std::floor(nw.region.y * f)), 0, h);
      y_hi = std::clamp(int(std::ceil((nw.region.y + nw.region.height) * f)) + 1, y_lo, h);
    }
    // Distance and direction narrowing decided on the finest stored level, where views are
    // densest; a coarser view is allowed when one of its children is.
    std::vector<std::vector<char>> allowed(m.levels.size());
    const bool narrow_views = nw.narrows_views();
    if (narrow_views) {
      allowed[0].resize(m.levels[0].views.size());
      for (std::size_t v = 0; v < allowed[0].size(); ++v) allowed[0][v] = ViewAllowed(m.levels[0].views[v], nw);
      for (std::size_t li = 1; li < m.levels.size(); ++li) {
        allowed[li].assign(m.levels[li].views.size(), 0);
        for (std::size_t v = 0; v < allowed[li].size(); ++v) {
          for (int c : m.levels[li].views[v].children) allowed[li][v] = allowed[li][v] || allowed[li - 1][std::size_t(c)];
        }
      }
    }
    // The scan runs over every second position in x and y (the 3x3 spread of the response
    // maps covers the pixel in between); the candidates kept are then placed on the best of
    // their 3x3 pixels.
    const int cw = (w + 1) / 2, ch = (h + 1) / 2;
    const int cx_lo = (x_lo + 1) / 2, cx_hi = (x_hi + 1) / 2, cy_lo = (y_lo + 1) / 2, cy_hi = (y_hi + 1) / 2;
    tbb::parallel_for(std::size_t(0), top.views.size(), [&](std::size_t vi) {
      const auto& view = top.views[vi];
      // A view with more features than the 16-bit sums hold (a large object close up, scanned
      // on a fine level) is scanned with an even subset of them (the samples' exact scores, the
      // tracking and the refinement take them all).
      const std::size_t n_all = view.features.size(), n = std::min(n_all, kMaxScanFeatures);
      if (n == 0) return;
      if (narrow_views && !allowed[std::size_t(top_index)][vi]) return;
      // Score rows are as long as the phase images' (stride S >= cw): then a feature's
      // responses over all rows of the region are one run of memory, added in one loop. The
      // columns past cw take responses from the next row; they are never read.
      const std::size_t S = std::size_t(maps.phase_cols);
      std::vector<std::uint16_t> score(std::size_t(ch) * S);
      const std::size_t run_begin = std::size_t(cy_lo) * S, run_end = std::size_t(cy_hi) * S;
      const double step = 1.0 / std::max(2.0f, view.radius_px);
      const int steps = std::max(1, int(std::ceil((roll_hi - roll_lo) / step - 1e-9)) + 1);
      const int threshold = int(std::ceil(0.85 * o.min_score * kResponseScale * double(n)));
      std::vector<Placed> placed(n_all);
      std::vector<const uchar*> runs(n);
      std::vector<Candidate> found;
      std::vector<std::pair<int, int>> peaks;
      for (int k = 0; k < steps; ++k) {
        const double r = steps == 1 ? 0.5 * (roll_lo + roll_hi) : roll_lo + (roll_hi - roll_lo) * k / (steps - 1);
        PlaceOnTop(view, r, &placed);
        // A feature's run of responses: position 2X + dx + margin of the padded map is in phase
        // (dx + margin) & 1, at X + ((dx + margin) >> 1).
        auto run_of = [&](const Placed& p) {
          const int u = p.dx + maps.margin, v = p.dy + maps.margin;
          return maps.Phase(p.orientation, v & 1, u & 1) + std::size_t(v >> 1) * S + std::size_t(u >> 1);
        };
        // The sums set the score inside the runs' span; outside it the score stays 0 from its
        // allocation (no clearing passes: the teapot's scan cleared 100 MB a frame).
        for (std::size_t f = 0; f < n; ++f) runs[f] = run_of(placed[n == n_all ? f : EvenSubsetIndex(f, n_all, n)]);
        ScanSums(runs.data(), n, run_begin, run_end, score.data(), true);
        ScanPeaks(score.data(), S, cw, ch, cx_lo, cx_hi, cy_lo, cy_hi, threshold, true, &peaks);
        for (const auto& [x, y] : peaks) {
          const int v = score[std::size_t(y) * S + std::size_t(x)];
          found.push_back({v / (kResponseScale * double(n)), int(vi), double(2 * x), double(2 * y), r});
        }
      }
      per_view[vi] = std::move(found);
    });
    std::vector<Candidate> all;
    std::size_t found = 0;
    for (const auto& f : per_view) found += f.size();
    all.reserve(found);
    for (const auto& f : per_view) all.insert(all.end(), f.begin(), f.end());
    BestFirst best_first(std::move(all));
    // A few per place: the top level cannot tell views that differ in small parts (a handle)
    // apart, so up to `per_place` candidates near each other (a quarter of the view's size) go
    // down the pyramid, where the finer levels decide.
    // Then, with `more_places`, the best candidate of each of up to that many places not yet
    // represented (a place whose candidates are few and weak at the top level, an object partly
    // hidden, would otherwise lose to a few textured places that fill the quota).
    // How many kept ones are at a candidate's place is counted per pixel as they are kept
    // (PlaceCounts).
    auto select = [&](auto& sorted, int per_place, int count, int more_places) {  // sorted: best first
      std::vector<Candidate> kept;
      PlaceCounts counts(w, h);
      auto keep = [&](const Candidate& c) {
        counts.Add(c, top.views[std::size_t(c.view)].radius_px);
        kept.push_back(c);
      };
      for (std::size_t i = 0; i < sorted.size() && int(kept.size()) < count; ++i) {
        if (counts.At(sorted[i]) < per_place) keep(sorted[i]);
      }
      for (std::size_t i = 0, added = 0; i < sorted.size() && int(added) < more_places; ++i) {
        if (counts.At(sorted[i]) > 0) continue;
        keep(sorted[i]);
        ++added;
      }
      return kept;
    };
    // kPool times as many as will be tracked, chosen on the samples' scores, each placed on the
    // best pixel of the 3x3 around it (inside the region) and scored there exactly: its features
    // at their own directions (no spread), scaled by 2, on the next finer level, best of the four
    // pixels it covers there. Then the ones tracked, chosen on those scores. The spread response
    // maps of a coarse level give any textured place nearly every orientation: among wood-grain
    // and speckled clutter a plain mug in full view ranked behind 500 samples on them.
    const int fine = top.level > 0 ? top.level - 1 : -1;
    const CameraIntrinsics k_fine = models.camera.AtLevel(std::max(0, fine));
    std::vector<Candidate> kept = select(best_first, kPool * o.per_place, kPool * o.candidates, o.more_places);
    // The samples' views placed once per view and rotation (a view has several samples).
    std::vector<std::pair<int, double>> placings;
    for (const auto& c : kept) placings.emplace_back(c.view, c.r);
    std::sort(placings.begin(), placings.end());
    placings.erase(std::unique(placings.begin(), placings.end()), placings.end());
    std::vector<std::vector<Placed>> placements(placings.size());
    tbb::parallel_for(std::size_t(0), placings.size(),
                      [&](std::size_t i) { PlaceOnTop(top.views[std::size_t(placings[i].first)], placings[i].second, &placements[i]); });
    tbb::parallel_for(std::size_t(0), kept.size(), [&](std::size_t i) {
      Candidate& c = kept[i];
      const auto& view = top.views[std::size_t(c.view)];
      const auto placing = std::lower_bound(placings.begin(), placings.end(), std::pair<int, double>(c.view, c.r));
      const std::vector<Placed>& placed = placements[std::size_t(placing - placings.begin())];
      const int x0 = int(c.x), y0 = int(c.y);
      std::vector<std::size_t> offsets(placed.size());
      for (std::size_t f = 0; f < placed.size(); ++f) offsets[f] = maps.Offset(placed[f].orientation, x0 + placed[f].dx, y0 + placed[f].dy);
      int best = -1;
      for (int ey = -1; ey <= 1; ++ey)
        for (int ex = -1; ex <= 1; ++ex) {
          const int fx = x0 + ex, fy = y0 + ey;
          if (fx < x_lo || fy < y_lo || fx >= x_hi || fy >= y_hi) continue;
          const uchar* at = maps.plain.data() + std::ptrdiff_t(ey) * maps.padded_cols + ex;
          int sum = 0;
          for (std::size_t off : offsets) sum += at[off];
          if (sum > best) {
            best = sum;
            c.x = fx;
            c.y = fy;
          }
        }
      if (fine < 0) {  // the scan was on the full image already: its score is exact
        c.score = best / (kResponseScale * double(placed.size()));
        return;
      }
      c.score = 0;
      for (int ey = 0; ey <= 1; ++ey)
        for (int ex = 0; ex <= 1; ++ex) {
          c.score = std::max(c.score, ScoreAt(view.columns, pyramid[std::size_t(fine)], k_fine, 2 * c.x + ex, 2 * c.y + ey, c.r, 2.0, 0.0, 0.0));
        }
    });
    std::stable_sort(kept.begin(), kept.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    // Samples whose exact score is far under min_score are not tracked: the first level down
    // drops a candidate under 0.9 min_score, and its best child there scores about as its parent
    // (on the bench_match frames none under 0.7 min_score and 9 of 924 under min_score reached the
    // end; they were three quarters of the samples and of the tracking's time).
    if (fine >= 0) {
      const auto first_under = std::find_if(kept.begin(), kept.end(), [&](const Candidate& c) { return c.score < kTrackFloor * o.min_score; });
      kept.erase(first_under, kept.end());
    }
    kept = select(kept, o.per_place, o.candidates, o.more_places);
    // The strongest `place_views` places among them (each by its first candidate) tried with
    // every view too; a view scoring above the place's best sample is tracked as well.
    if (fine >= 0 && o.place_views > 0) {
      std::vector<Candidate> places;
      std::vector<double> bars;
      for (const auto& c : kept) {
        if (int(places.size()) >= o.place_views) break;
        bool near = false;
        for (const auto& p : places) near = near || SamePlace(c, p, top.views[std::size_t(p.view)].radius_px);
        if (near) continue;
        double bar = 0;
        for (const auto& k : kept) bar = SamePlace(k, c, top.views[std::size_t(c.view)].radius_px) ? std::max(bar, k.score) : bar;
        places.push_back(c);
        bars.push_back(bar);
      }
      std::vector<std::vector<Candidate>> more(places.size());
      tbb::parallel_for(std::size_t(0), places.size(), [&](std::size_t i) {
        for (const auto& c : PlaceViews(top, narrow_views ? &allowed[std::size_t(top_index)] : nullptr, pyramid[std::size_t(fine)], k_fine, places[i], bars[i],
                                        kTrackFloor * o.min_score, o.greediness)) {
          bool tracked_already = false;
          for (const auto& k : kept) tracked_already = tracked_already || (k.view == c.view && k.r == c.r && SamePlace(k, c, top.views[std::size_t(c.view)].radius_px));
          if (!tracked_already) more[i].push_back(c);
        }
      });
      for (const auto& added : more) kept.insert(kept.end(), added.begin(), added.end());
    }
    std::vector<Candidate> tracked(kept.size());
    tbb::parallel_for(std::size_t(0), kept.size(), [&](std::size_t i) {
      tracked[i] = Track(m, models.camera, pyramid, kept[i], o, narrow_views ? &allowed : nullptr, top_index, roll_lo, roll_hi);
    });
    // The strongest few places (as many as matches are asked for, at least 4): the best of the
    // matched view's relatives.
    std::vector<std::size_t> order(tracked.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return tracked[a].score > tracked[b].score; });
    std::vector<std::size_t> strongest;
    const std::size_t polish = std::size_t(std::max(4, o.num_matches));
    for (std::size_t i : order) {
      if (tracked[i].score < o.min_score || strongest.size() >= polish) break;
      bool near = false;
      for (std::size_t j : strongest) near = near || SamePlace(tracked[i], tracked[j], m.levels.front().views[std::size_t(tracked[j].view)].radius_px);
      if (!near) strongest.push_back(i);
    }
    tbb::parallel_for(std::size_t(0), strongest.size(), [&](std::size_t i) {
      Candidate& c = tracked[strongest[i]];
      // A climb through view space: to the best relative until the view stays (a few steps).
      for (int step = 0; step < 4; ++step) {
        const Candidate next = BestRelative(m, models.camera, pyramid, c, o, narrow_views ? &allowed[0] : nullptr, roll_lo, roll_hi);
        const bool moved = next.view != c.view;
        c = next;
        if (!moved) break;
      }
    });
    tbb::parallel_for(std::size_t(0), tracked.size(), [&](std::size_t i) {
      if (tracked[i].score >= o.min_score) tracked[i] = PlaceBelowFinest(m, models.camera, pyramid, tracked[i], o, roll_lo, roll_hi);
    });
    std::vector<Match> matches;
    const CameraIntrinsics& k = models.camera;
    for (const auto& c : tracked) {
      if (c.score < o.min_score) continue;
      const auto& view = m.levels.front().views[std::size_t(c.view)];
      Match match;
      match.model = int(mi);
      match.view = c.view;
      match.score = c.score;
      match.x = c.x;
      match.y = c.y;
      match.rotation_rad = c.r;
      // The view looks at the object centre; turn the camera so that the centre falls on the
      // matched pixel, after rolling it by the matched rotation.
      Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
      turn.linear() = PlacementRotation(k, c.x, c.y, c.r);
      match.camera_from_object = turn * view.camera_from_object;
      const double scale = std::pow(2.0, m.levels.front().level);
      double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
      for (std::size_t i = 0; i < view.features.size(); ++i) {
        const Eigen::Vector2d u = PlaceFeature(k, turn.linear(), view.columns.dx[i], view.columns.dy[i], scale);
        const double px = u.x(), py = u.y();
        x0 = std::min(x0, px);
        y0 = std::min(y0, py);
        x1 = std::max(x1, px);
        y1 = std::max(y1, py);
      }
      match.box = cv::Rect2d(x0, y0, std::max(1.0, x1 - x0), std::max(1.0, y1 - y0));
      matches.push_back(match);
    }
    std::stable_sort(matches.begin(), matches.end(), [](const Match& a, const Match& b) { return a.score > b.score; });
    std::vector<Match> final_matches;
    for (const auto& mt : matches) {
      bool overlaps = false;
      for (const auto& f : final_matches) overlaps = overlaps || BoxIoU(mt.box, f.box) > o.max_overlap;
      if (overlaps) continue;
      final_matches.push_back(mt);
      if (o.num_matches > 0 && int(final_matches.size()) >= o.num_matches) break;
    }
    out.insert(out.end(), final_matches.begin(), final_matches.end());
  }
  return out;
}

std::size_t ViewsWithin(const SearchModels& models, const SearchOptions::PoseNarrowing& narrowing) {
  std::size_t n = 0;
  for (const auto& m : models.models) {
    for (const auto& v : m.levels.front().views) n += !narrowing.narrows_views() || ViewAllowed(v, narrowing);
  }
  return n;
}

}  // namespace protofind
