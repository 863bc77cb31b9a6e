#include "online/refine/pose_refinement.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>

#include <immintrin.h>
#include <tbb/parallel_for.h>

namespace protofind {
namespace {

// The full-resolution level as the refinement reads it: raw pointers and row strides, taken
// once (not through the cv::Mat headers at every read).
class EdgeImage {
 public:
  explicit EdgeImage(const GradientLevel& g)
      : bins_(g.bins.ptr<uchar>(0)),
        magnitude_(g.magnitude.ptr<float>(0)),
        direction_(g.direction.ptr<float>(0)),
        score_direction_(g.score_direction.empty() ? direction_ : g.score_direction.ptr<float>(0)),
        bins_row_(g.bins.step1()),
        magnitude_row_(g.magnitude.step1()),
        direction_row_(g.direction.step1()),
        score_direction_row_(g.score_direction.empty() ? direction_row_ : g.score_direction.step1()),
        w_(g.magnitude.cols),
        h_(g.magnitude.rows) {}
  // Whether the pixel nearest (x, y), (*px, *py), is inside and has a direction.
  bool Pixel(double x, double y, int* px, int* py) const {
    *px = cvRound(x);
    *py = cvRound(y);
    return unsigned(*px) < unsigned(w_) && unsigned(*py) < unsigned(h_) && bins_[std::size_t(*py) * bins_row_ + std::size_t(*px)] != 0;
  }
  // Gradient magnitude at the pixel nearest (x, y) when its direction is within `min_cos` of
  // `normal` (polarity ignored), else 0; `*any` gets the magnitude whatever the direction (0 where
  // the pixel has none).
  double Strength(double x, double y, const Eigen::Vector2d& normal, double min_cos, double* any) const {
    int px, py;
    *any = 0;
    if (!Pixel(x, y, &px, &py)) return 0;
    *any = magnitude_[std::size_t(py) * magnitude_row_ + std::size_t(px)];
    const float* d = Direction(px, py);
    if (std::abs(d[0] * normal.x() + d[1] * normal.y()) < min_cos) return 0;
    return *any;
  }
  // Gradient magnitude at (x, y), bilinear between the four pixels around it; 0 off the image.
  double Magnitude(double x, double y) const {
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= w_ || y0 + 1 >= h_) return 0;
    const double fx = x - x0, fy = y - y0;
    const float* r0 = magnitude_ + std::size_t(y0) * magnitude_row_ + std::size_t(x0);
    const float* r1 = r0 + magnitude_row_;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  }
  // At the pixel nearest (x, y), the gradient as the score counts it (GradientLevel::
  // score_direction, where the level has one; of length w <= 1) against `normal`: *agreement gets
  // w |cos|, *place w |cos|^kPlaceScorePower (RefinedPose::place_score); both 0 where there is
  // no gradient.
  void Agreement(double x, double y, const Eigen::Vector2d& normal, double* agreement, double* place) const {
    *agreement = *place = 0;
    const int px = cvRound(x), py = cvRound(y);
    if (unsigned(px) >= unsigned(w_) || unsigned(py) >= unsigned(h_)) return;
    const float* d = score_direction_ + std::size_t(py) * score_direction_row_ + 2 * std::size_t(px);
    const double a = std::abs(d[0] * normal.x() + d[1] * normal.y());
    if (a == 0) return;
    *agreement = a;
    // cos^2, then by repeated squaring cos^16; w is 1 but for gradients under min_contrast.
    static_assert(kPlaceScorePower == 16);
    const double w2 = double(d[0]) * d[0] + double(d[1]) * d[1];
    const bool unit = w2 >= 1 - 1e-6;
    double p = unit ? a * a : std::min(1.0, a * a / w2);
    p *= p;
    p *= p;
    p *= p;
    *place = unit ? p : std::sqrt(w2) * p;
  }

 private:
  const float* Direction(int px, int py) const { return direction_ + std::size_t(py) * direction_row_ + 2 * std::size_t(px); }
  const uchar* bins_;
  const float* magnitude_;
  const float* direction_;
  const float* score_direction_;
  std::size_t bins_row_, magnitude_row_, direction_row_, score_direction_row_;  // elements per row
  int w_, h_;
};

// For a lazily made level: its pixels within `margin` of the points `projected` holds (the first
// `count`; those not ok are left out).
void EnsureAround(const GradientLevel& level, const ProjectedEdges& projected, std::size_t count, int margin) {
  if (!level.lazy()) return;
  constexpr double kFar = 1e9;
  double x_lo = kFar, x_hi = -kFar, y_lo = kFar, y_hi = -kFar;
  for (std::size_t i = 0; i < count; ++i) {
    const bool ok = projected.ok[i] != 0;
    x_lo = std::min(x_lo, ok ? projected.ux[i] : kFar);
    x_hi = std::max(x_hi, ok ? projected.ux[i] : -kFar);
    y_lo = std::min(y_lo, ok ? projected.uy[i] : kFar);
    y_hi = std::max(y_hi, ok ? projected.uy[i] : -kFar);
  }
  level.EnsureCovering(x_lo, y_lo, x_hi, y_hi, margin);
}

// One iteration's normal equations over a run of points.
struct Normal {
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  double sum_w = 0, sum_we2 = 0;
  int used = 0;
  void Add(const Normal& o) {
    h += o.h;
    b += o.b;
    sum_w += o.sum_w;
    sum_we2 += o.sum_we2;
    used += o.used;
  }
};

// The search range along the normals after an iteration with `range`: narrowing down to 2 px.
double NarrowedRange(double range) { return std::max(2.0, range * 0.6); }

// Points per block of the refinement's sums (a block is one task).
constexpr std::size_t kBlock = ProjectedEdges::kSize;
// The widest search along a normal, in pixels (RefineOptions::search_px is held to it).
constexpr int kMaxReach = 32;

// ProjectEdges' arithmetic for one point (i of `p`, into j of `out`). `m` is the pose's 4x4
// matrix, column-major.
inline void ProjectOne(const CameraIntrinsics& k, const double* m, const EdgeColumns& p, std::size_t i, ProjectedEdges* out, std::size_t j) {
  const double px = p.x[i], py = p.y[i], pz = p.z[i];
  const double cx = ((m[0] * px + m[4] * py) + m[8] * pz) + m[12];
  const double cy = ((m[1] * px + m[5] * py) + m[9] * pz) + m[13];
  const double cz = ((m[2] * px + m[6] * py) + m[10] * pz) + m[14];
  const double ux = k.fx * cx / cz + k.cx, uy = k.fy * cy / cz + k.cy;
  const double zz = cz * cz;
  const double d00 = k.fx / cz, d02 = -k.fx * cx / zz, d11 = k.fy / cz, d12 = -k.fy * cy / zz;
  const double tx = p.tx[i], ty = p.ty[i], tz = p.tz[i];
  const double r0 = (m[0] * tx + m[4] * ty) + m[8] * tz;
  const double r1 = (m[1] * tx + m[5] * ty) + m[9] * tz;
  const double r2 = m[2] * tx + (m[6] * ty + m[10] * tz);
  const double t0 = (d00 * r0 + 0.0 * r1) + d02 * r2;
  const double t1 = (0.0 * r0 + d11 * r1) + d12 * r2;
  const double len = std::sqrt(t0 * t0 + t1 * t1);
  const double nx = -t1 / len, ny = t0 / len;
  out->cx[j] = cx;
  out->cy[j] = cy;
  out->cz[j] = cz;
  out->ux[j] = ux;
  out->uy[j] = uy;
  out->nx[j] = nx;
  out->ny[j] = ny;
  out->ax[j] = d00 * nx + 0.0 * ny;
  out->ay[j] = 0.0 * nx + d11 * ny;
  out->az[j] = d02 * nx + d12 * ny;
  out->ok[j] = !(cz <= 1e-6) && !(len < 1e-6);
}

__attribute__((target("avx2"))) inline __m256d Splat(double v) { return _mm256_set1_pd(v); }
__attribute__((target("avx2"))) inline __m256d Add4(__m256d a, __m256d b) { return _mm256_add_pd(a, b); }
__attribute__((target("avx2"))) inline __m256d Mul4(__m256d a, __m256d b) { return _mm256_mul_pd(a, b); }
__attribute__((target("avx2"))) inline __m256d Div4(__m256d a, __m256d b) { return _mm256_div_pd(a, b); }

// ProjectOne for four points at a time (i .. i + 3 into j .. j + 3).
__attribute__((target("avx2"))) void ProjectFour(const CameraIntrinsics& k, const double* m, const EdgeColumns& p, std::size_t i, ProjectedEdges* out,
                                                 std::size_t j) {
  const __m256d zero = _mm256_setzero_pd();
  const __m256d px = _mm256_loadu_pd(&p.x[i]), py = _mm256_loadu_pd(&p.y[i]), pz = _mm256_loadu_pd(&p.z[i]);
  const __m256d cx = Add4(Add4(Add4(Mul4(Splat(m[0]), px), Mul4(Splat(m[4]), py)), Mul4(Splat(m[8]), pz)), Splat(m[12]));
  const __m256d cy = Add4(Add4(Add4(Mul4(Splat(m[1]), px), Mul4(Splat(m[5]), py)), Mul4(Splat(m[9]), pz)), Splat(m[13]));
  const __m256d cz = Add4(Add4(Add4(Mul4(Splat(m[2]), px), Mul4(Splat(m[6]), py)), Mul4(Splat(m[10]), pz)), Splat(m[14]));
  const __m256d fx = Splat(k.fx), fy = Splat(k.fy), nfx = Splat(-k.fx), nfy = Splat(-k.fy);
  const __m256d ux = Add4(Div4(Mul4(fx, cx), cz), Splat(k.cx)), uy = Add4(Div4(Mul4(fy, cy), cz), Splat(k.cy));
  const __m256d zz = Mul4(cz, cz);
  const __m256d d00 = Div4(fx, cz), d02 = Div4(Mul4(nfx, cx), zz), d11 = Div4(fy, cz), d12 = Div4(Mul4(nfy, cy), zz);
  const __m256d tx = _mm256_loadu_pd(&p.tx[i]), ty = _mm256_loadu_pd(&p.ty[i]), tz = _mm256_loadu_pd(&p.tz[i]);
  const __m256d r0 = Add4(Add4(Mul4(Splat(m[0]), tx), Mul4(Splat(m[4]), ty)), Mul4(Splat(m[8]), tz));
  const __m256d r1 = Add4(Add4(Mul4(Splat(m[1]), tx), Mul4(Splat(m[5]), ty)), Mul4(Splat(m[9]), tz));
  const __m256d r2 = Add4(Mul4(Splat(m[2]), tx), Add4(Mul4(Splat(m[6]), ty), Mul4(Splat(m[10]), tz)));
  const __m256d t0 = Add4(Add4(Mul4(d00, r0), Mul4(zero, r1)), Mul4(d02, r2));
  const __m256d t1 = Add4(Add4(Mul4(zero, r0), Mul4(d11, r1)), Mul4(d12, r2));
  const __m256d len = _mm256_sqrt_pd(Add4(Mul4(t0, t0), Mul4(t1, t1)));
  const __m256d nx = Div4(_mm256_sub_pd(zero, t1), len), ny = Div4(t0, len);
  _mm256_storeu_pd(&out->cx[j], cx);
  _mm256_storeu_pd(&out->cy[j], cy);
  _mm256_storeu_pd(&out->cz[j], cz);
  _mm256_storeu_pd(&out->ux[j], ux);
  _mm256_storeu_pd(&out->uy[j], uy);
  _mm256_storeu_pd(&out->nx[j], nx);
  _mm256_storeu_pd(&out->ny[j], ny);
  _mm256_storeu_pd(&out->ax[j], Add4(Mul4(d00, nx), Mul4(zero, ny)));
  _mm256_storeu_pd(&out->ay[j], Add4(Mul4(zero, nx), Mul4(d11, ny)));
  _mm256_storeu_pd(&out->az[j], Add4(Mul4(d02, nx), Mul4(d12, ny)));
  // Not <= (unordered counts as in front) and not < (unordered counts as long): as ProjectOne's tests.
  const __m256d ok = _mm256_and_pd(_mm256_cmp_pd(cz, Splat(1e-6), _CMP_NLE_UQ), _mm256_cmp_pd(len, Splat(1e-6), _CMP_NLT_UQ));
  const int bits = _mm256_movemask_pd(ok);
  for (int b = 0; b < 4; ++b) out->ok[j + std::size_t(b)] = (bits >> b) & 1;
}

}  // namespace

void EdgeColumns::Add(const Eigen::Vector3d& point, const Eigen::Vector3d& tangent) {
  x.push_back(point.x());
  y.push_back(point.y());
  z.push_back(point.z());
  tx.push_back(tangent.x());
  ty.push_back(tangent.y());
  tz.push_back(tangent.z());
}

void EdgeColumns::Resize(std::size_t n) {
  for (auto* column : {&x, &y, &z, &tx, &ty, &tz}) column->resize(n);
}

void EdgeColumns::Set(std::size_t i, const Eigen::Vector3d& point, const Eigen::Vector3d& tangent) {
  x[i] = point.x();
  y[i] = point.y();
  z[i] = point.z();
  tx[i] = tangent.x();
  ty[i] = tangent.y();
  tz[i] = tangent.z();
}

void ProjectEdges(const CameraIntrinsics& k, const Eigen::Isometry3d& pose, const EdgeColumns& points, std::size_t begin, std::size_t count,
                  ProjectedEdges* out, bool simd) {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  const double* m = pose.matrix().data();
  std::size_t j = 0;
  if (simd && avx2) {
    for (; j + 4 <= count; j += 4) ProjectFour(k, m, points, begin + j, out, j);
  }
  for (; j < count; ++j) ProjectOne(k, m, points, begin + j, out, j);
}

RefineOptions ContinuedAfter(const RefineOptions& o, int done) {
  RefineOptions next = o;
  for (int it = 0; it < done; ++it) next.search_px = NarrowedRange(next.search_px);
  next.iterations = std::max(0, o.iterations - done);
  return next;
}

Eigen::Vector3d EdgeTangent(const CameraIntrinsics& k, const Eigen::Isometry3d& pose, const Eigen::Vector3d& point_m, double normal_rad) {
  const Eigen::Vector3d c = pose * point_m;
  if (c.z() <= 1e-6) return Eigen::Vector3d::Zero();
  // The projection's Jacobian j = [[a, 0, b], [0, d, e]]; the shortest 3D direction that j maps
  // onto the image tangent s is j^T (j j^T)^-1 s, written out (2x2 inverse in closed form).
  const double iz = 1.0 / c.z();
  const double a = k.fx * iz, b = -a * c.x() * iz, d = k.fy * iz, e = -d * c.y() * iz;
  const double m00 = a * a + b * b, m01 = b * e, m11 = d * d + e * e;
  const double det = m00 * m11 - m01 * m01;
  const double sx = -std::sin(normal_rad), sy = std::cos(normal_rad);
  const double gx = (m11 * sx - m01 * sy) / det, gy = (m00 * sy - m01 * sx) / det;
  return pose.linear().transpose() * Eigen::Vector3d(a * gx, d * gy, b * gx + e * gy);
}

RefinedPose RefinePose(const std::vector<EdgePoint>& points, const GradientLevel& level, const CameraIntrinsics& k, const Eigen::Isometry3d& start,
                       const RefineOptions& o) {
  RefinedPose out;
  out.camera_from_object = start;
  // Each point's edge tangent in 3D: its own, or the direction, across the viewing ray, that
  // projects onto the edge's image tangent at the start pose.
  std::vector<std::size_t> in_front;
  in_front.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if ((start * points[i].point_m).z() > 1e-6) in_front.push_back(i);
  }
  if (in_front.size() < 6) return out;
  EdgeColumns prepared;
  prepared.Resize(in_front.size());
  // In the iterations' blocks (each its own points: the same values whatever the thread count).
  auto prepare = [&](std::size_t block) {
    const std::size_t end = std::min(in_front.size(), (block + 1) * kBlock);
    for (std::size_t j = block * kBlock; j < end; ++j) {
      const EdgePoint& p = points[in_front[j]];
      prepared.Set(j, p.point_m, p.tangent_m.isZero() ? EdgeTangent(k, start, p.point_m, p.normal_rad) : p.tangent_m);
    }
  };
  const std::size_t blocks = (prepared.size() + kBlock - 1) / kBlock;
  if (blocks > 1) {
    tbb::parallel_for(std::size_t(0), blocks, prepare);
  } else {
    prepare(0);
  }
  const EdgeImage image(level);
  Eigen::Isometry3d pose = start;
  double range = o.search_px;
  double tukey = o.tukey_px * std::max(1.0, range / 3);
  Eigen::Matrix<double, 6, 6> last_h = Eigen::Matrix<double, 6, 6>::Identity();
  double last_sigma2 = 1;
  for (int it = 0; it < o.iterations; ++it) {
    // The points' contributions summed in fixed blocks, the blocks in parallel and added in
    // order: the same sums whatever the thread count.
    const int r = std::min(kMaxReach, int(std::ceil(range)));
    const double c_t = tukey;
    std::vector<Normal> partial(blocks);
    auto accumulate = [&](std::size_t block) {
      Normal& acc = partial[block];
      const std::size_t begin = block * kBlock, count = std::min(kBlock, prepared.size() - begin);
      ProjectedEdges projected;
      ProjectEdges(k, pose, prepared, begin, count, &projected);
      EnsureAround(level, projected, count, r + 3);  // the edge search's reach, one more pixel, and the interpolation's
      for (std::size_t i = 0; i < count; ++i) {
        if (!projected.ok[i]) continue;
        const Eigen::Vector2d u(projected.ux[i], projected.uy[i]), n(projected.nx[i], projected.ny[i]);
        // The nearest compatible edge along the normal (a local maximum of the gradient
        // magnitude), then sub-pixel: the strongest edge in range may be another one. The
        // strengths read so far are those of t in [-d - 1, d + 1] as the search widens to d.
        double profile[2 * kMaxReach + 3], magnitudes[2 * kMaxReach + 3];
        double* at = profile + r + 1;  // at[t] for t in [-r-1, r+1]
        double* magnitude = magnitudes + r + 1;  // the same pixels' magnitudes, whatever their direction
        auto read = [&](int t) { at[t] = image.Strength(u.x() + t * n.x(), u.y() + t * n.y(), n, o.min_cos, &magnitude[t]); };
        auto peak = [&](int t) { return at[t] > 0 && at[t] >= at[t - 1] && at[t] >= at[t + 1]; };
        read(-1);
        read(0);
        read(1);
        // Where the edge whose peak is at t lies along the normal, to sub-pixel: the vertex of the
        // parabola through the magnitudes at t - 1, t and t + 1 (interpolated, or those read).
        auto place = [&](int t) {
          double sm, s0 = at[t], sp;
          if (o.interpolate) {
            sm = image.Magnitude(u.x() + (t - 1) * n.x(), u.y() + (t - 1) * n.y());
            s0 = image.Magnitude(u.x() + t * n.x(), u.y() + t * n.y());
            sp = image.Magnitude(u.x() + (t + 1) * n.x(), u.y() + (t + 1) * n.y());
          } else {  // the neighbours' magnitudes, read with theirs when the search compared them
            sm = magnitude[t - 1];
            sp = magnitude[t + 1];
          }
          const double denom = sm - 2 * s0 + sp;
          return t + (denom < 0 ? std::clamp(0.5 * (sm - sp) / denom, -0.5, 0.5) : 0.0);
        };
        int best_t = 0;
        bool found = peak(0);
        for (int d = 1; d <= r && !found; ++d) {  // nearer first
          read(-d - 1);
          const bool negative = peak(-d);
          if (negative && !o.interpolate) {  // the negative side first
            best_t = -d;
            found = true;
            break;
          }
          read(d + 1);
          const bool positive = peak(d);
          // With interpolated places, edges on both sides a whole pixel apart go by their
          // sub-pixel places: the normals all point into the image's upper half (their angles are
          // in [0, pi)), so "the negative side first" would pull the pose one way.
          if (negative && positive) {
            best_t = std::abs(place(d)) < std::abs(place(-d)) ? d : -d;
          } else if (negative || positive) {
            best_t = negative ? -d : d;
          }
          found = negative || positive;
        }
        if (!found) continue;
        const double e = -place(best_t);  // residual: projection minus edge, along n
        if (std::abs(e) > c_t) continue;
        const double q = 1 - (e / c_t) * (e / c_t);
        const double w = q * q;
        // The residual's derivative by the twist (rotation w, translation t; d c = w x c + t):
        // with a = du^T n, d e = a . (w x c + t) = (c x a) . w + a . t.
        const Eigen::Vector3d a(projected.ax[i], projected.ay[i], projected.az[i]), c(projected.cx[i], projected.cy[i], projected.cz[i]);
        Eigen::Matrix<double, 6, 1> jr;
        jr << c.cross(a), a;
        for (int col = 0; col < 6; ++col) {  // the upper half, column by column (as Eigen's rankUpdate, inline)
          const double wc = w * jr[col];
          for (int row = 0; row <= col; ++row) acc.h(row, col) += wc * jr[row];
        }
        acc.b += (w * e) * jr;
        acc.sum_w += w;
        acc.sum_we2 += w * e * e;
        acc.used++;
      }
    };
    if (blocks > 1) {
      tbb::parallel_for(std::size_t(0), blocks, accumulate);
    } else if (blocks == 1) {
      accumulate(0);
    }
    Normal total;
    for (const Normal& part : partial) total.Add(part);
    total.h.triangularView<Eigen::StrictlyLower>() = total.h.transpose();  // the blocks filled the upper half
    const Eigen::Matrix<double, 6, 6>& h = total.h;
    const Eigen::Matrix<double, 6, 1>& b = total.b;
    const double sum_w = total.sum_w, sum_we2 = total.sum_we2;
    const int used = total.used;
    if (used < 6) break;
    // A touch of damping: the distance is weakly held by edges alone.
    Eigen::Matrix<double, 6, 6> damped = h;
    damped.diagonal() *= 1.0 + 1e-3;
    const Eigen::Matrix<double, 6, 1> xi = -damped.ldlt().solve(b);
    if (!xi.allFinite()) break;
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d w = xi.head<3>();
    if (w.norm() > 0) delta.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    delta.translation() = xi.tail<3>();
    pose = delta * pose;
    out.inliers = used;
    out.rms_px = std::sqrt(sum_we2 / std::max(1e-12, sum_w));
    last_h = h;
    last_sigma2 = sum_we2 / std::max(1.0, double(used - 6));
    const bool narrow = range <= 2.0;
    range = NarrowedRange(range);
    tukey = narrow && o.final_tukey_px > 0 ? std::max(o.final_tukey_px, 0.6 * tukey) : o.tukey_px * std::max(1.0, range / 3);
    // Converged once the search is narrow and the step moves no point (of a sample spread over
    // the view) further than `converged_px` in the image.
    if (range <= 2.0 && (o.final_tukey_px <= 0 || tukey <= o.final_tukey_px)) {
      double moved = 0;
      for (std::size_t i = 0; i < prepared.size(); i += std::max<std::size_t>(1, prepared.size() / 16)) {
        const Eigen::Vector3d after = pose * Eigen::Vector3d(prepared.x[i], prepared.y[i], prepared.z[i]), before = delta.inverse() * after;
        if (after.z() > 1e-6 && before.z() > 1e-6) moved = std::max(moved, (k.Project(after) - k.Project(before)).norm());
      }
      if (moved < o.converged_px) {
        out.converged = true;
        break;
      }
    }
  }
  out.camera_from_object = pose;
  Eigen::Matrix<double, 6, 6> cov = last_h.inverse() * last_sigma2;
  if (cov.allFinite()) out.covariance = cov;
  // The score at the refined pose: edge points on image edges of their direction.
  double sum = 0, place_sum = 0;
  ProjectedEdges projected;
  for (std::size_t begin = 0; begin < prepared.size(); begin += kBlock) {
    const std::size_t count = std::min(kBlock, prepared.size() - begin);
    ProjectEdges(k, pose, prepared, begin, count, &projected);
    EnsureAround(level, projected, count, 1);
    for (std::size_t i = 0; i < count; ++i) {
      if (!projected.ok[i]) continue;
      double agreement, place;
      image.Agreement(projected.ux[i], projected.uy[i], Eigen::Vector2d(projected.nx[i], projected.ny[i]), &agreement, &place);
      sum += agreement;
      place_sum += place;
    }
  }
  out.score = sum / double(prepared.size());
  out.place_score = place_sum / double(prepared.size());
  return out;
}

}  // namespace protofind
