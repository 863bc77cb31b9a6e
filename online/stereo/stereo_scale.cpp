#include "online/stereo/stereo_scale.h"

#include <cmath>

namespace protofind {

StereoScale MeasureStereoScale(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& angles, const Eigen::Isometry3d& left_pose,
                               const GradientLevel& right, const CameraIntrinsics& k, double baseline_m, const StereoScaleOptions& o) {
  StereoScale out;
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> z, a;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d c = left_pose * points[i];
    if (c.z() <= 1e-6) continue;
    uv.push_back(k.Project(c));
    z.push_back(c.z());
    a.push_back(angles[i]);
  }
  if (uv.size() < 6) return out;
  double zm = 0;
  for (double v : z) zm += v;
  zm /= double(z.size());
  const double fb = k.fx * baseline_m;
  // Score of the edges shifted by disparity d at the mean depth (d * zm / z_i at each point).
  auto score = [&](double d) {
    double sum = 0;
    for (std::size_t i = 0; i < uv.size(); ++i) {
      const int x = int(std::lround(uv[i].x() - d * zm / z[i])), y = int(std::lround(uv[i].y()));
      if (x < 0 || y < 0 || x >= right.angle.cols || y >= right.angle.rows || !right.bins.at<uchar>(y, x)) continue;
      sum += std::abs(std::cos(a[i] - right.angle.at<float>(y, x)));
    }
    return sum / double(uv.size());
  };
  const double d_lo = fb / (zm * o.scale_max), d_hi = fb / (zm * o.scale_min);
  std::vector<double> ds, ss;
  for (double d = d_lo; d <= d_hi; d += o.step_px) {
    ds.push_back(d);
    ss.push_back(score(d));
  }
  if (ds.size() < 3) return out;
  std::size_t best = 0;
  for (std::size_t i = 1; i < ss.size(); ++i) {
    if (ss[i] > ss[best]) best = i;
  }
  out.score = ss[best];
  if (ss[best] < o.min_score || best == 0 || best + 1 == ss.size()) return out;  // no peak inside the range
  const double denom = ss[best - 1] - 2 * ss[best] + ss[best + 1];
  const double offset = denom < 0 ? std::clamp(0.5 * (ss[best - 1] - ss[best + 1]) / denom, -0.5, 0.5) : 0.0;
  const double d = ds[best] + offset * o.step_px;
  // Spread: the disparities whose score stays within 0.05 of the peak.
  std::size_t lo = best, hi = best;
  while (lo > 0 && ss[lo - 1] >= ss[best] - 0.05) --lo;
  while (hi + 1 < ss.size() && ss[hi + 1] >= ss[best] - 0.05) ++hi;
  const double sigma_d = std::max(o.step_px, ds[hi] - ds[lo]) / 4;
  out.ok = true;
  out.disparity_px = d;
  out.scale = fb / (d * zm);
  out.scale_sigma = out.scale * sigma_d / d;
  out.camera_from_object = left_pose;
  out.camera_from_object.translation() *= out.scale;
  return out;
}

}  // namespace protofind
