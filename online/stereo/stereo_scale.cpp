#include "online/stereo/stereo_scale.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace protofind {

namespace {

struct Projected {
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> z, angle;
  double z_mean = 0, z_min = 0, z_max = 0;
};

// The subpixel column of the strongest gradient near `x` on row `y` whose direction agrees with
// `angle` (within ~25 degrees); NaN when there is none.
double EdgeColumn(const GradientLevel& g, double x, int y, double angle, int reach) {
  const int x0 = int(std::lround(x));
  if (y < 0 || y >= g.magnitude.rows) return std::nan("");
  const float* mag = g.magnitude.ptr<float>(y);
  const float* dir = g.direction.ptr<float>(y);
  const double ca = std::cos(angle), sa = std::sin(angle);
  const uchar* bins = g.bins.ptr<uchar>(y);
  int best = -1;
  float best_mag = 0;
  for (int c = x0 - reach; c <= x0 + reach; ++c) {
    if (c < 1 || c + 1 >= g.magnitude.cols || !bins[c]) continue;
    if (std::abs(ca * dir[2 * c] + sa * dir[2 * c + 1]) < 0.9) continue;
    if (mag[c] > best_mag && mag[c] >= mag[c - 1] && mag[c] >= mag[c + 1]) {
      best_mag = mag[c];
      best = c;
    }
  }
  if (best < 0) return std::nan("");
  const double a = mag[best - 1], b = mag[best], c = mag[best + 1];
  const double denom = a - 2 * b + c;
  const double off = denom < 0 ? std::clamp(0.5 * (a - c) / denom, -0.5, 0.5) : 0.0;
  return best + off;
}

// The mean of the values within 3 robust sigmas of their median, with its standard error.
bool RobustMean(std::vector<double> v, double floor, double* mean, double* sigma, int* inliers) {
  if (v.size() < 6) return false;
  std::vector<double> s = v;
  std::nth_element(s.begin(), s.begin() + long(s.size() / 2), s.end());
  const double med = s[s.size() / 2];
  for (double& x : s) x = std::abs(x - med);
  std::nth_element(s.begin(), s.begin() + long(s.size() / 2), s.end());
  const double limit = std::max(floor, 3 * 1.4826 * s[s.size() / 2]);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (double x : v) {
    if (std::abs(x - med) > limit) continue;
    sum += x;
    sum2 += x * x;
    n++;
  }
  if (n < 6) return false;
  *mean = sum / n;
  *sigma = std::sqrt(std::max(0.0, sum2 / n - *mean * *mean) / n);
  *inliers = n;
  return true;
}

DisparityEstimate EdgeDisparity(const Projected& p, const StereoFrame& f, double d_lo, double d_hi, const StereoScaleOptions& o, double* score_out) {
  DisparityEstimate e;
  const GradientLevel& right = f.right;
  // The best common shift (d at the mean depth, d z_m / z_i at each point).
  auto score = [&](double d) {
    double sum = 0;
    for (std::size_t i = 0; i < p.uv.size(); ++i) {
      const int x = int(std::lround(p.uv[i].x() - d * p.z_mean / p.z[i])), y = int(std::lround(p.uv[i].y()));
      if (x < 0 || y < 0 || x >= right.direction.cols || y >= right.direction.rows || !right.bins.at<uchar>(y, x)) continue;
      const cv::Vec2f g = right.direction.at<cv::Vec2f>(y, x);
      sum += std::abs(std::cos(p.angle[i]) * g[0] + std::sin(p.angle[i]) * g[1]);
    }
    return sum / double(p.uv.size());
  };
  std::vector<double> ds, ss;
  for (double d = d_lo; d <= d_hi; d += o.step_px) {
    ds.push_back(d);
    ss.push_back(score(d));
  }
  if (ds.size() < 3) return e;
  const std::size_t best = std::size_t(std::max_element(ss.begin(), ss.end()) - ss.begin());
  *score_out = ss[best];
  if (ss[best] < o.min_score || best == 0 || best + 1 == ss.size()) return e;  // no peak inside the range
  const double d0 = ds[best];
  // Each point's edge in both images, to a fraction of a pixel.
  std::vector<double> per_point;
  for (std::size_t i = 0; i < p.uv.size(); ++i) {
    if (std::abs(std::cos(p.angle[i])) < 0.5) continue;  // the edge runs along the row
    const int y = int(std::lround(p.uv[i].y()));
    const double xl = EdgeColumn(f.left, p.uv[i].x(), y, p.angle[i], 2);
    if (!std::isfinite(xl)) continue;
    const double shift = d0 * p.z_mean / p.z[i];
    const double xr = EdgeColumn(right, xl - shift, y, p.angle[i], 2);
    if (!std::isfinite(xr)) continue;
    per_point.push_back((xl - xr) * p.z[i] / p.z_mean);
  }
  double mean = 0, sigma = 0;
  int n = 0;
  if (!RobustMean(per_point, 0.3, &mean, &sigma, &n)) return e;
  e.ok = true;
  e.disparity_px = mean;
  e.sigma_px = std::max(sigma, 0.02);
  e.samples = n;
  e.quality = ss[best] * double(n) / double(per_point.size());
  return e;
}

DisparityEstimate NccDisparity(const Projected& p, const StereoFrame& f, double d_lo, double d_hi, const StereoScaleOptions& o) {
  DisparityEstimate e;
  if (f.left_grey.empty() || f.right_grey.empty()) return e;
  std::vector<cv::Point2f> pts;
  for (const auto& u : p.uv) pts.emplace_back(float(u.x()), float(u.y()));
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  const cv::Rect box = cv::boundingRect(hull) & cv::Rect(0, 0, f.left_grey.cols, f.left_grey.rows);
  if (box.width < 8 || box.height < 8) return e;
  cv::Mat mask = cv::Mat::zeros(box.size(), CV_8U);
  std::vector<cv::Point> poly;
  for (const auto& h : hull) poly.emplace_back(int(std::lround(h.x)) - box.x, int(std::lround(h.y)) - box.y);
  cv::fillConvexPoly(mask, poly, cv::Scalar(255));
  const int shrink = std::max(2, std::min(box.width, box.height) / 10);
  cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * shrink + 1, 2 * shrink + 1}));
  std::vector<cv::Point> inside;
  cv::findNonZero(mask, inside);
  if (inside.size() < 50) return e;
  // Template statistics.
  const cv::Mat& L = f.left_grey;
  const cv::Mat& R = f.right_grey;
  std::vector<double> t;
  t.reserve(inside.size());
  double tm = 0;
  for (const auto& q : inside) {
    t.push_back(L.at<uchar>(q.y + box.y, q.x + box.x));
    tm += t.back();
  }
  tm /= double(t.size());
  double tv = 0;
  for (double& v : t) {
    v -= tm;
    tv += v * v;
  }
  if (tv < 25.0 * double(t.size())) return e;  // no texture to correlate (std < 5 grey levels)
  auto ncc = [&](int d) {
    double sm = 0, s2 = 0, st = 0;
    int n = 0;
    for (std::size_t i = 0; i < inside.size(); ++i) {
      const int x = inside[i].x + box.x - d, y = inside[i].y + box.y;
      if (x < 0 || x >= R.cols) continue;
      const double v = R.at<uchar>(y, x);
      sm += v;
      s2 += v * v;
      st += v * t[i];
      n++;
    }
    if (n < int(inside.size()) * 9 / 10) return -1.0;
    const double var = s2 - sm * sm / n;
    return var > 0 ? st / std::sqrt(var * tv) : -1.0;
  };
  const int lo = int(std::floor(d_lo)), hi = int(std::ceil(d_hi));
  std::vector<double> c;
  for (int d = lo; d <= hi; ++d) c.push_back(ncc(d));
  if (c.size() < 3) return e;
  const std::size_t best = std::size_t(std::max_element(c.begin(), c.end()) - c.begin());
  e.quality = c[best];
  if (c[best] < o.min_ncc || best == 0 || best + 1 == c.size()) return e;
  const double denom = c[best - 1] - 2 * c[best] + c[best + 1];
  const double off = denom < 0 ? std::clamp(0.5 * (c[best - 1] - c[best + 1]) / denom, -0.5, 0.5) : 0.0;
  const double d = double(lo) + double(best) + off;
  e.ok = true;
  e.disparity_px = d;
  e.samples = int(inside.size());
  // The peak's own width, and where in the object's depth the texture lies (front surface to
  // the edge points' mean): up to d (z_m / z_min - 1).
  const double width = denom < 0 ? std::sqrt(std::max(0.0, -2 * (1 - c[best]) / denom)) : 1.0;
  e.sigma_px = std::hypot(width / std::sqrt(double(inside.size()) / 50.0), 0.5 * d * (p.z_mean / p.z_min - 1));
  return e;
}

}  // namespace

StereoScale MeasureStereoScale(const std::vector<EdgePoint>& points, const Eigen::Isometry3d& left_pose, const StereoFrame& frame,
                               const CameraIntrinsics& k, double baseline_m, const StereoScaleOptions& o) {
  StereoScale out;
  Projected p;
  for (const auto& e : points) {
    const Eigen::Vector3d c = left_pose * e.point_m;
    if (c.z() <= 1e-6) continue;
    p.uv.push_back(k.Project(c));
    p.z.push_back(c.z());
    p.angle.push_back(e.normal_rad);
  }
  if (p.uv.size() < 6) {
    out.failure = "too few edge points in front of the camera";
    return out;
  }
  for (double v : p.z) p.z_mean += v;
  p.z_mean /= double(p.z.size());
  p.z_min = *std::min_element(p.z.begin(), p.z.end());
  p.z_max = *std::max_element(p.z.begin(), p.z.end());
  const double fb = k.fx * baseline_m;
  const double d_lo = fb / (p.z_mean * o.scale_max), d_hi = fb / (p.z_mean * o.scale_min);
  // What EdgeDisparity reads of lazily made levels: the left frame at the points, the right one
  // along their rows over the disparity range (each point's shift d z_mean / z), and the edge
  // columns' reach (3 px) about both, twice on the right (its edge is sought about the left one's).
  double x_lo = p.uv[0].x(), x_hi = x_lo, y_lo = p.uv[0].y(), y_hi = y_lo;
  for (const auto& u : p.uv) {
    x_lo = std::min(x_lo, u.x());
    x_hi = std::max(x_hi, u.x());
    y_lo = std::min(y_lo, u.y());
    y_hi = std::max(y_hi, u.y());
  }
  frame.left.EnsureCovering(x_lo, y_lo, x_hi, y_hi, 4);
  frame.right.EnsureCovering(x_lo - d_hi * p.z_mean / p.z_min, y_lo, x_hi - d_lo * p.z_mean / p.z_max, y_hi, 7);
  out.edges = EdgeDisparity(p, frame, d_lo, d_hi, o, &out.score);
  out.ncc = NccDisparity(p, frame, d_lo, d_hi, o);
  const DisparityEstimate* use = nullptr;
  if (out.edges.ok) use = &out.edges;
  if (out.ncc.ok && (!use || out.ncc.sigma_px < use->sigma_px)) use = &out.ncc;
  if (!use || !(use->disparity_px > 0)) {
    out.failure = "no disparity of the object in the plausible range (scale " + std::to_string(o.scale_min).substr(0, 4) + "-" +
                  std::to_string(o.scale_max).substr(0, 4) + " of the model; are left and right swapped?)";
    return out;
  }
  out.ok = true;
  out.method = use == &out.edges ? "edges" : "ncc";
  out.disparity_px = use->disparity_px;
  out.disparity_sigma_px = use->sigma_px;
  out.depth_m = fb / use->disparity_px;
  out.scale = fb / (use->disparity_px * p.z_mean);
  out.scale_sigma = out.scale * use->sigma_px / use->disparity_px;
  out.camera_from_object = left_pose;
  out.camera_from_object.translation() *= out.scale;
  return out;
}

}  // namespace protofind
