#include "offline/views/view_sampling.h"

#include <cmath>
#include <limits>

#include "common/error.h"

namespace protofind {

void ViewSamplingOptions::Check() const {
  if (!(pixel_step > 0 && pixel_step <= 100)) throw UsageError("pixel_step: must be in (0, 100]");
  if (levels < 1 || levels > 8) throw UsageError("levels: " + std::to_string(levels) + " is outside [1, 8]");
  if (finest_level < 0 || finest_level >= levels) throw UsageError("finest_level: must be in [0, levels)");
}

Eigen::Isometry3d ViewPose::camera_from_object() const {
  const Eigen::Vector3d eye(distance_m * std::cos(latitude_rad) * std::cos(longitude_rad),
                            distance_m * std::cos(latitude_rad) * std::sin(longitude_rad), distance_m * std::sin(latitude_rad));
  const Eigen::Vector3d forward = -eye.normalized();  // camera z
  // Image y points down, so that object +z is image-up; at the poles, use the longitude's
  // direction as the reference instead.
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(forward.dot(up)) > 1.0 - 1e-9) up = -Eigen::Vector3d(std::cos(longitude_rad), std::sin(longitude_rad), 0.0);
  const Eigen::Vector3d x = forward.cross(up).normalized();  // camera x (image right)
  const Eigen::Vector3d y = forward.cross(x);                // camera y (image down)
  Eigen::Matrix3d object_from_camera_rotation;
  object_from_camera_rotation.col(0) = x;
  object_from_camera_rotation.col(1) = y;
  object_from_camera_rotation.col(2) = forward;
  Eigen::Isometry3d object_from_camera = Eigen::Isometry3d::Identity();
  object_from_camera.linear() = object_from_camera_rotation;
  object_from_camera.translation() = eye;
  return object_from_camera.inverse();
}

namespace {

// Evenly spaced values over [lo, hi] no further apart than `step`; a full circle does not
// repeat its first value.
std::vector<double> Steps(double lo, double hi, double step, bool circular) {
  const double span = hi - lo;
  if (span <= 0) return {lo};
  const bool full = circular && span >= 2 * M_PI - 1e-9;
  const int n = std::max(1, int(std::ceil(span / step - 1e-9)));
  std::vector<double> out;
  for (int i = 0; i <= n; ++i) {
    if (full && i == n) break;
    out.push_back(lo + span * i / n);
  }
  return out;
}

double AngleBetween(const ViewPose& a, const ViewPose& b) {
  const Eigen::Vector3d u(std::cos(a.latitude_rad) * std::cos(a.longitude_rad), std::cos(a.latitude_rad) * std::sin(a.longitude_rad),
                          std::sin(a.latitude_rad));
  const Eigen::Vector3d v(std::cos(b.latitude_rad) * std::cos(b.longitude_rad), std::cos(b.latitude_rad) * std::sin(b.longitude_rad),
                          std::sin(b.latitude_rad));
  return std::acos(std::clamp(u.dot(v), -1.0, 1.0));
}

}  // namespace

std::vector<ViewLevel> SampleViews(const PoseRange& range, double object_radius_m, const ViewSamplingOptions& options) {
  options.Check();
  range.Check("pose range");
  if (!(object_radius_m > 0) || !std::isfinite(object_radius_m)) throw UsageError("object radius must be > 0");
  const double f = 0.5 * (range.camera.fx + range.camera.fy);
  std::vector<ViewLevel> levels(std::size_t(options.levels - options.finest_level));
  for (int l = options.finest_level; l < options.levels; ++l) {
    ViewLevel& lv = levels[std::size_t(l - options.finest_level)];
    lv.level = l;
    const double px = options.pixel_step * std::pow(2.0, l);
    // A viewpoint rotation by a moves a model point at radius r by about f * r * a / d pixels;
    // worst at the nearest distance.
    lv.angle_step_rad = std::min(M_PI / 2, px * range.distance_min_m / (f * object_radius_m));
    lv.distance_ratio = 1.0 + px * range.distance_min_m / (f * object_radius_m);
    std::vector<double> distances = {range.distance_min_m};
    while (distances.back() * lv.distance_ratio < range.distance_max_m) distances.push_back(distances.back() * lv.distance_ratio);
    if (range.distance_max_m > distances.back() * (1 + 1e-9)) distances.push_back(range.distance_max_m);
    const auto lats = Steps(range.latitude_min_rad, range.latitude_max_rad, lv.angle_step_rad, false);
    for (double lat : lats) {
      // Along a circle of latitude, the same angle needs fewer steps (by cos(latitude)).
      const double c = std::max(std::cos(lat), 1e-3);
      const auto lons = Steps(range.longitude_min_rad, range.longitude_max_rad, lv.angle_step_rad / c, true);
      for (double lon : lons) {
        for (double d : distances) lv.views.push_back({lon, lat, d});
      }
    }
  }
  // Each view's parent: the nearest coarser view, by viewing angle first, then by log distance.
  for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
    const auto& coarse = levels[l + 1].views;
    auto& lv = levels[l];
    lv.parent.resize(lv.views.size());
    for (std::size_t i = 0; i < lv.views.size(); ++i) {
      double best = std::numeric_limits<double>::max();
      int best_j = 0;
      for (std::size_t j = 0; j < coarse.size(); ++j) {
        const double cost = AngleBetween(lv.views[i], coarse[j]) + 1e-3 * std::abs(std::log(lv.views[i].distance_m / coarse[j].distance_m));
        if (cost < best) {
          best = cost;
          best_j = int(j);
        }
      }
      lv.parent[i] = best_j;
    }
  }
  levels.back().parent.assign(levels.back().views.size(), -1);
  return levels;
}

}  // namespace protofind
