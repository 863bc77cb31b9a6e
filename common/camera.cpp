#include "common/camera.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace protofind {
namespace {

constexpr double kDeg = M_PI / 180.0;

std::string Num(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

}  // namespace

void CameraIntrinsics::Check(const std::string& where) const {
  auto bad = [&](const std::string& field, double value, const std::string& rule) {
    throw InputError(where + ": camera." + field + " is " + Num(value) + "; " + rule);
  };
  if (!(fx > 0) || !std::isfinite(fx)) bad("fx", fx, "expected a focal length in pixels > 0");
  if (!(fy > 0) || !std::isfinite(fy)) bad("fy", fy, "expected a focal length in pixels > 0");
  if (width < 1 || width > 100000) bad("width", width, "expected an image width in pixels in [1, 100000]");
  if (height < 1 || height > 100000) bad("height", height, "expected an image height in pixels in [1, 100000]");
  if (!(cx >= 0 && cx <= width)) bad("cx", cx, "expected a principal point inside the image, [0, width]");
  if (!(cy >= 0 && cy <= height)) bad("cy", cy, "expected a principal point inside the image, [0, height]");
}

CameraIntrinsics CameraIntrinsics::AtLevel(int level) const {
  CameraIntrinsics c = *this;
  const double s = std::pow(0.5, level);
  c.fx *= s;
  c.fy *= s;
  c.cx = (cx + 0.5) * s - 0.5;
  c.cy = (cy + 0.5) * s - 0.5;
  c.width = std::max(1, int(std::lround(width * s)));
  c.height = std::max(1, int(std::lround(height * s)));
  return c;
}

nlohmann::json CameraIntrinsics::ToJson() const {
  return {{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}, {"width", width}, {"height", height}};
}

void PoseRange::Check(const std::string& where) const {
  auto interval = [&](const std::string& name, double lo, double hi, double min_allowed, double max_allowed, double unit,
                      const std::string& unit_name) {
    const double a = lo / unit, b = hi / unit;
    if (!std::isfinite(a) || a < min_allowed || a > max_allowed) {
      throw InputError(where + ": " + name + "_min_" + unit_name + " is " + Num(a) + "; expected a value in [" +
                       Num(min_allowed) + ", " + Num(max_allowed) + "]");
    }
    if (!std::isfinite(b) || b < min_allowed || b > max_allowed) {
      throw InputError(where + ": " + name + "_max_" + unit_name + " is " + Num(b) + "; expected a value in [" +
                       Num(min_allowed) + ", " + Num(max_allowed) + "]");
    }
    if (a > b) {
      throw InputError(where + ": " + name + "_min_" + unit_name + " (" + Num(a) + ") is larger than " + name + "_max_" +
                       unit_name + " (" + Num(b) + ")");
    }
  };
  interval("longitude", longitude_min_rad, longitude_max_rad, -360, 360, kDeg, "deg");
  if (longitude_max_rad - longitude_min_rad > 2 * M_PI + 1e-9) {
    throw InputError(where + ": longitude_max_deg - longitude_min_deg is more than 360");
  }
  interval("latitude", latitude_min_rad, latitude_max_rad, -90, 90, kDeg, "deg");
  interval("roll", roll_min_rad, roll_max_rad, -180, 180, kDeg, "deg");
  interval("distance", distance_min_m, distance_max_m, 1e-3, 1e3, 1.0, "m");
  camera.Check(where);
}

nlohmann::json PoseRange::ToJson() const {
  return {{"longitude_min_deg", longitude_min_rad / kDeg}, {"longitude_max_deg", longitude_max_rad / kDeg},
          {"latitude_min_deg", latitude_min_rad / kDeg},   {"latitude_max_deg", latitude_max_rad / kDeg},
          {"roll_min_deg", roll_min_rad / kDeg},           {"roll_max_deg", roll_max_rad / kDeg},
          {"distance_min_m", distance_min_m},              {"distance_max_m", distance_max_m},
          {"camera", camera.ToJson()}};
}

}  // namespace protofind
