#include "online/refine/free_space.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "common/error.h"

namespace protofind {

namespace {
constexpr double kScaleWindow = 0.02;

// The middle of the densest window of kScaleWindow among `ratios` within [lo, hi]; hi when none is.
double DensestRatio(std::vector<double>* r, double lo, double hi) {
  std::vector<double>& ratios = *r;
  ratios.erase(std::remove_if(ratios.begin(), ratios.end(), [&](double x) { return x < lo || x > hi; }), ratios.end());
  if (ratios.empty()) return hi;
  std::sort(ratios.begin(), ratios.end());
  std::size_t best_begin = 0, best_end = 0;
  for (std::size_t i = 0, j = 0; i < ratios.size(); ++i) {
    j = std::max(j, i);
    while (j < ratios.size() && ratios[j] <= ratios[i] * (1 + kScaleWindow)) ++j;
    if (j - i > best_end - best_begin) best_begin = i, best_end = j;
  }
  return ratios[(best_begin + best_end) / 2];
}
}  // namespace

DepthFrame MakeDepthFrame(const cv::Mat& depth_m, int radius_px, double noise_m) {
  if (depth_m.type() != CV_32FC1) throw InputError("a depth map must be one channel of 32-bit floats");
  DepthFrame out;
  out.noise_m = noise_m;
  out.depth = depth_m.clone();
  out.depth.forEach<float>([](float& v, const int*) {
    if (!(v > 0) || !std::isfinite(v)) v = 0;
  });
  // Unknown depths as the largest float for the minimum, so that it takes any known one in the window.
  cv::Mat far = out.depth.clone();
  far.setTo(FLT_MAX, out.depth == 0);
  cv::erode(far, out.nearest, cv::getStructuringElement(cv::MORPH_RECT, {2 * radius_px + 1, 2 * radius_px + 1}), {-1, -1}, 1, cv::BORDER_CONSTANT,
            cv::Scalar(FLT_MAX));
  out.nearest.setTo(0, out.nearest == FLT_MAX);
  return out;
}

FreeSpace CheckFreeSpace(const std::vector<EdgePoint>& points, const Eigen::Isometry3d& pose, const CameraIntrinsics& k, const DepthFrame& depth,
                         const FreeSpaceOptions& options) {
  FreeSpace out;
  const double margin_m = options.margin_m + 2 * depth.noise_m;
  std::vector<double> model_z, measured, ratios;
  model_z.reserve(points.size());
  measured.reserve(points.size());
  ratios.reserve(points.size());
  for (const EdgePoint& p : points) {
    const Eigen::Vector3d c = pose * p.point_m;
    if (c.z() <= 0) continue;
    const Eigen::Vector2d u = k.Project(c);
    const int x = int(std::lround(u.x())), y = int(std::lround(u.y()));
    if (x < 0 || y < 0 || x >= depth.depth.cols || y >= depth.depth.rows) continue;
    const float d = depth.nearest.at<float>(y, x);
    if (!(d > 0)) continue;
    model_z.push_back(c.z());
    measured.push_back(d);
    const float own = depth.depth.at<float>(y, x);
    if (own > 0 && own <= d * (1 + options.margin_share) + margin_m) ratios.push_back(own / c.z());
  }
  out.tested = int(model_z.size());
  if (out.tested == 0) return out;
  if (ratios.empty()) {  // every point by a depth edge: the window's depths, then
    for (std::size_t i = 0; i < model_z.size(); ++i) ratios.push_back(measured[i] / model_z[i]);
  }
  out.scale = options.scale > 0 ? options.scale : DensestRatio(&ratios, options.scale_min, options.scale_max);
  for (std::size_t i = 0; i < model_z.size(); ++i) {
    const double z = out.scale * model_z[i];
    if (measured[i] > z * (1 + options.margin_share) + margin_m) out.seen_through++;
  }
  return out;
}

}  // namespace protofind
