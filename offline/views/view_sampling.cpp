#include "offline/views/view_sampling.h"

#include <algorithm>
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

// Evenly spaced values over [lo, lo + span] no further apart than `step`; a full circle does not
// repeat its first value.
struct Row {
  double lo = 0, span = 0;
  int n = 1;      // intervals
  bool full = false;
  int count() const { return span <= 0 ? 1 : (full ? n : n + 1); }
  double at(int i) const { return span <= 0 ? lo : lo + span * i / n; }
};

Row MakeRow(double lo, double hi, double step, bool circular) {
  Row r;
  r.lo = lo;
  r.span = hi - lo;
  if (r.span <= 0) return r;
  r.full = circular && r.span >= 2 * M_PI - 1e-9;
  r.n = std::max(1, int(std::ceil(r.span / step - 1e-9)));
  return r;
}

// One distance of a level: rows of latitude, each with its longitudes.
struct Shell {
  double distance_m = 0;
  Row latitudes;
  std::vector<Row> longitudes;  // one per latitude
  std::vector<std::size_t> first;  // index of each row's first view in the level
};

struct LevelGrid {
  std::vector<Shell> shells;
  std::size_t views = 0;
};

// A viewpoint rotation by a moves a model point at radius r by about f * r * a / d pixels, and a
// distance step from d to d * q moves it by about (q - 1) * f * r / d: both steps grow with the
// distance, so far shells need fewer views.
LevelGrid MakeGrid(const PoseRange& range, double radius, double px) {
  const double f = 0.5 * (range.camera.fx + range.camera.fy);
  LevelGrid g;
  std::vector<double> distances = {range.distance_min_m};
  while (true) {
    const double d = distances.back();
    const double next = d * (1.0 + px * d / (f * radius));
    if (next >= range.distance_max_m * (1 - 1e-9)) break;
    distances.push_back(next);
  }
  if (range.distance_max_m > distances.back() * (1 + 1e-9)) distances.push_back(range.distance_max_m);
  for (double d : distances) {
    Shell s;
    s.distance_m = d;
    const double step = std::min(M_PI / 2, px * d / (f * radius));
    s.latitudes = MakeRow(range.latitude_min_rad, range.latitude_max_rad, step, false);
    for (int i = 0; i < s.latitudes.count(); ++i) {
      // Along a circle of latitude, the same angle needs fewer steps (by cos(latitude)).
      const double c = std::max(std::cos(s.latitudes.at(i)), 1e-3);
      s.longitudes.push_back(MakeRow(range.longitude_min_rad, range.longitude_max_rad, std::min(2 * M_PI, step / c), true));
      s.first.push_back(g.views);
      g.views += std::size_t(s.longitudes.back().count());
    }
    g.shells.push_back(std::move(s));
  }
  return g;
}

Eigen::Vector3d Direction(double longitude, double latitude) {
  return {std::cos(latitude) * std::cos(longitude), std::cos(latitude) * std::sin(longitude), std::sin(latitude)};
}

// The view of `g` nearest to (longitude, latitude, distance): the shell nearest in log distance,
// then the nearest viewpoint of its two nearest latitude rows. Constant time per query.
int NearestView(const LevelGrid& g, const ViewPose& v) {
  std::size_t best_shell = 0;
  double best_ratio = std::numeric_limits<double>::max();
  for (std::size_t s = 0; s < g.shells.size(); ++s) {
    const double r = std::abs(std::log(v.distance_m / g.shells[s].distance_m));
    if (r < best_ratio) {
      best_ratio = r;
      best_shell = s;
    }
  }
  const Shell& shell = g.shells[best_shell];
  const Eigen::Vector3d dir = Direction(v.longitude_rad, v.latitude_rad);
  const Row& lat = shell.latitudes;
  const int n_lat = lat.count();
  const double u = lat.span > 0 ? (v.latitude_rad - lat.lo) / lat.span * lat.n : 0.0;
  const int i0 = std::clamp(int(std::floor(u)), 0, n_lat - 1);
  double best = -2;
  int best_view = 0;
  for (int i = std::max(0, i0 - 1); i <= std::min(n_lat - 1, i0 + 2); ++i) {
    const Row& lon = shell.longitudes[std::size_t(i)];
    const int n_lon = lon.count();
    const double w = lon.span > 0 ? (v.longitude_rad - lon.lo) / lon.span * lon.n : 0.0;
    const int j0 = int(std::floor(w));
    for (int j = j0 - 1; j <= j0 + 2; ++j) {
      int k = j;
      if (lon.full) k = ((k % n_lon) + n_lon) % n_lon;
      if (k < 0 || k >= n_lon) continue;
      const double c = dir.dot(Direction(lon.at(k), lat.at(i)));
      if (c > best) {
        best = c;
        best_view = int(shell.first[std::size_t(i)] + std::size_t(k));
      }
    }
  }
  return best_view;
}

}  // namespace

std::size_t CountViews(const PoseRange& range, double object_radius_m, const ViewSamplingOptions& options, int level) {
  options.Check();
  range.Check("pose range");
  if (!(object_radius_m > 0) || !std::isfinite(object_radius_m)) throw UsageError("object radius must be > 0");
  return MakeGrid(range, object_radius_m, options.pixel_step * std::pow(2.0, level)).views;
}

std::vector<ViewLevel> SampleViews(const PoseRange& range, double object_radius_m, const ViewSamplingOptions& options) {
  options.Check();
  range.Check("pose range");
  if (!(object_radius_m > 0) || !std::isfinite(object_radius_m)) throw UsageError("object radius must be > 0");
  const double f = 0.5 * (range.camera.fx + range.camera.fy);
  std::vector<ViewLevel> levels;
  std::vector<LevelGrid> grids;
  for (int l = options.finest_level; l < options.levels; ++l) {
    const double px = options.pixel_step * std::pow(2.0, l);
    grids.push_back(MakeGrid(range, object_radius_m, px));
    ViewLevel lv;
    lv.level = l;
    lv.angle_step_rad = std::min(M_PI / 2, px * range.distance_min_m / (f * object_radius_m));
    lv.distance_ratio = 1.0 + px * range.distance_min_m / (f * object_radius_m);
    lv.views.reserve(grids.back().views);
    for (const Shell& s : grids.back().shells) {
      for (int i = 0; i < s.latitudes.count(); ++i) {
        const Row& lon = s.longitudes[std::size_t(i)];
        for (int k = 0; k < lon.count(); ++k) lv.views.push_back({lon.at(k), s.latitudes.at(i), s.distance_m});
      }
    }
    levels.push_back(std::move(lv));
  }
  for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
    auto& lv = levels[l];
    lv.parent.resize(lv.views.size());
    for (std::size_t i = 0; i < lv.views.size(); ++i) lv.parent[i] = NearestView(grids[l + 1], lv.views[i]);
  }
  levels.back().parent.assign(levels.back().views.size(), -1);
  return levels;
}

}  // namespace protofind
