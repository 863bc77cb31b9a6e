#include "formats/pose_range_io.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <set>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"

namespace fs = std::filesystem;

namespace protofind {
namespace {

// YAML is a superset of JSON for these files, so one YAML parse reads both; the node is turned
// into JSON so that checking happens in one place.
nlohmann::json ToJson(const YAML::Node& node) {
  if (node.IsMap()) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& kv : node) j[kv.first.as<std::string>()] = ToJson(kv.second);
    return j;
  }
  if (node.IsSequence()) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& v : node) j.push_back(ToJson(v));
    return j;
  }
  if (node.IsScalar()) {
    const std::string s = node.Scalar();
    try {
      std::size_t used = 0;
      const double v = std::stod(s, &used);
      if (used == s.size()) return v;
    } catch (const std::exception&) {
    }
    return s;
  }
  return nullptr;
}

double Field(const nlohmann::json& obj, const std::string& key, const std::string& where, const std::string& prefix) {
  if (!obj.contains(key)) throw InputError(where + ": field '" + prefix + key + "' is missing");
  if (!obj[key].is_number()) throw InputError(where + ": field '" + prefix + key + "' must be a number, found " + JsonText(obj[key]));
  return obj[key].get<double>();
}

void RefuseUnknown(const nlohmann::json& obj, const std::set<std::string>& known, const std::string& where, const std::string& prefix) {
  for (const auto& [k, v] : obj.items()) {
    if (!known.count(k)) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
      throw InputError(where + ": unknown field '" + prefix + k + "' (expected " + list + ")");
    }
  }
}

int WholeNumber(double v, const std::string& where, const std::string& field) {
  if (std::floor(v) != v) throw InputError(where + ": field '" + field + "' must be a whole number of pixels");
  return int(v);
}

Eigen::Vector3d Vec3(const nlohmann::json& obj, const std::string& key, const std::string& where, const std::string& prefix) {
  if (!obj.contains(key)) throw InputError(where + ": field '" + prefix + key + "' is missing");
  const auto& a = obj[key];
  if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number()) {
    throw InputError(where + ": field '" + prefix + key + "' must be three numbers [x, y, z], found " + JsonText(a));
  }
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

double Optional(const nlohmann::json& obj, const std::string& key, double fallback, const std::string& where) {
  return obj.contains(key) ? Field(obj, key, where, "") : fallback;
}

CameraIntrinsics CameraField(const nlohmann::json& doc, const std::string& where) {
  if (!doc.contains("camera") || !doc["camera"].is_object()) {
    throw InputError(where + ": field 'camera' is missing or not an object {fx, fy, cx, cy, width, height}");
  }
  const auto& cam = doc["camera"];
  RefuseUnknown(cam, {"fx", "fy", "cx", "cy", "width", "height"}, where, "camera.");
  CameraIntrinsics c;
  c.fx = Field(cam, "fx", where, "camera.");
  c.fy = Field(cam, "fy", where, "camera.");
  c.cx = Field(cam, "cx", where, "camera.");
  c.cy = Field(cam, "cy", where, "camera.");
  c.width = WholeNumber(Field(cam, "width", where, "camera."), where, "camera.width");
  c.height = WholeNumber(Field(cam, "height", where, "camera."), where, "camera.height");
  c.Check(where);
  return c;
}

}  // namespace

PoseRange DerivePoseRange(const WorldDescription& w, const std::string& where) {
  w.camera.Check(where);
  const Eigen::Vector3d forward_raw = w.camera_look_at_m - w.camera_position_m;
  if (!(forward_raw.norm() > 1e-6)) throw InputError(where + ": camera_look_at_m equals camera_position_m");
  if (w.places.empty()) throw InputError(where + ": 'places' is empty; name at least one box where the object may stand");
  if (!(w.position_uncertainty_m >= 0) || !(w.tilt_uncertainty_deg >= 0 && w.tilt_uncertainty_deg <= 45) ||
      !(w.distance_margin >= 0 && w.distance_margin <= 2) || !(w.object_height_m >= 0)) {
    throw InputError(where + ": position_uncertainty_m, object_height_m must be >= 0, tilt_uncertainty_deg in [0, 45], distance_margin in [0, 2]");
  }
  // The robot camera: level (no roll about its axis), looking at camera_look_at_m.
  const Eigen::Vector3d z = forward_raw.normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 1 - 1e-9) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << x, y, z;
  const double tilt = w.tilt_uncertainty_deg * M_PI / 180.0;
  double lat_lo = 1e9, lat_hi = -1e9, d_lo = 1e9, d_hi = -1e9, roll_lo = 1e9, roll_hi = -1e9;
  for (const auto& place : w.places) {
    const std::string pw = where + ": place '" + place.name + "'";
    if (!((place.max_m - place.min_m).minCoeff() >= 0)) throw InputError(pw + ": min_m must not exceed max_m");
    const Eigen::Vector3d lo = place.min_m - Eigen::Vector3d(w.position_uncertainty_m, w.position_uncertainty_m, 0);
    const Eigen::Vector3d hi = place.max_m + Eigen::Vector3d(w.position_uncertainty_m, w.position_uncertainty_m, 0);
    std::size_t seen = 0;
    constexpr int kSteps = 8;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; j <= kSteps; ++j) {
        for (int k = 0; k <= 1; ++k) {
          const Eigen::Vector3d base(lo.x() + (hi.x() - lo.x()) * i / kSteps, lo.y() + (hi.y() - lo.y()) * j / kSteps, k ? hi.z() : lo.z());
          const Eigen::Vector3d centre = base + Eigen::Vector3d(0, 0, 0.5 * w.object_height_m);
          const Eigen::Vector3d c = world_from_camera.transpose() * (centre - w.camera_position_m);
          if (c.z() <= 0) continue;
          const Eigen::Vector2d px = w.camera.Project(c);
          const double u = px.x(), v = px.y();
          if (u < 0 || v < 0 || u >= w.camera.width || v >= w.camera.height) continue;  // not in the picture
          seen++;
          const Eigen::Vector3d to_camera = w.camera_position_m - centre;
          const double d = to_camera.norm();
          const double lat = std::asin(std::clamp(to_camera.z() / d, -1.0, 1.0));
          // Roll: the angle between image-up and the object's +z as the camera sees it there.
          const Eigen::Vector3d c2 = world_from_camera.transpose() * (centre + Eigen::Vector3d(0, 0, 0.01) - w.camera_position_m);
          const Eigen::Vector2d object_up = w.camera.Project(c2) - px;
          const double roll = std::atan2(object_up.x(), -object_up.y());
          lat_lo = std::min(lat_lo, lat);
          lat_hi = std::max(lat_hi, lat);
          d_lo = std::min(d_lo, d);
          d_hi = std::max(d_hi, d);
          roll_lo = std::min(roll_lo, roll);
          roll_hi = std::max(roll_hi, roll);
        }
      }
    }
    if (seen == 0) throw InputError(pw + ": no part of it is in the camera's picture; check camera_position_m / camera_look_at_m");
  }
  PoseRange r;
  // A standing object may be turned any way about its vertical axis.
  r.longitude_min_rad = -M_PI;
  r.longitude_max_rad = M_PI;
  r.latitude_min_rad = std::max(-M_PI / 2, lat_lo - tilt);
  r.latitude_max_rad = std::min(M_PI / 2, lat_hi + tilt);
  r.roll_min_rad = std::max(-M_PI, roll_lo - tilt);
  r.roll_max_rad = std::min(M_PI, roll_hi + tilt);
  // The model's scale is not the real object's: a model s times too large is matched at s times
  // the distance.
  r.distance_min_m = d_lo / (1 + w.distance_margin);
  r.distance_max_m = d_hi * (1 + w.distance_margin);
  r.camera = w.camera;
  r.Check(where + " (derived pose range)");
  return r;
}

WorldDescription ReadWorldDescription(const nlohmann::json& doc, const std::string& where) {
  RefuseUnknown(doc, {"camera", "camera_position_m", "camera_look_at_m", "places", "position_uncertainty_m", "tilt_uncertainty_deg",
                      "distance_margin", "object_height_m"},
                where, "");
  WorldDescription w;
  w.camera = CameraField(doc, where);
  w.camera_position_m = Vec3(doc, "camera_position_m", where, "");
  w.camera_look_at_m = Vec3(doc, "camera_look_at_m", where, "");
  w.position_uncertainty_m = Optional(doc, "position_uncertainty_m", 0.0, where);
  w.tilt_uncertainty_deg = Optional(doc, "tilt_uncertainty_deg", 0.0, where);
  w.distance_margin = Optional(doc, "distance_margin", 0.2, where);
  w.object_height_m = Optional(doc, "object_height_m", 0.0, where);
  if (!doc["places"].is_array()) throw InputError(where + ": field 'places' must be a list of {name, min_m, max_m}");
  int i = 0;
  for (const auto& p : doc["places"]) {
    const std::string prefix = "places[" + std::to_string(i++) + "].";
    if (!p.is_object()) throw InputError(where + ": field '" + prefix + "' must be {name, min_m, max_m}");
    RefuseUnknown(p, {"name", "min_m", "max_m"}, where, prefix);
    WorldPlace place;
    place.name = p.contains("name") && p["name"].is_string() ? p["name"].get<std::string>() : prefix;
    place.min_m = Vec3(p, "min_m", where, prefix);
    place.max_m = Vec3(p, "max_m", where, prefix);
    w.places.push_back(place);
  }
  return w;
}

PoseRange ReadPoseRange(const fs::path& path) {
  const std::string where = path.string();
  const std::string text = ReadFileBytes(path);
  nlohmann::json doc;
  try {
    doc = ToJson(YAML::Load(text));
  } catch (const YAML::Exception& e) {
    throw InputError(where + ": not valid YAML or JSON (line " + std::to_string(e.mark.line + 1) + ": " + e.msg + ")");
  }
  if (!doc.is_object()) throw InputError(where + ": expected a pose range (an object of fields)");
  if (doc.contains("places")) return DerivePoseRange(ReadWorldDescription(doc, where), where);
  return PoseRangeFromJson(doc, where);
}

PoseRange PoseRangeFromJson(const nlohmann::json& doc, const std::string& where) {
  if (!doc.is_object()) throw InputError(where + ": expected a pose range (an object of fields)");
  static const std::set<std::string> kFields = {"longitude_min_deg", "longitude_max_deg", "latitude_min_deg",
                                                "latitude_max_deg",  "roll_min_deg",      "roll_max_deg",
                                                "distance_min_m",    "distance_max_m",    "camera"};
  RefuseUnknown(doc, kFields, where, "");
  constexpr double kDeg = M_PI / 180.0;
  PoseRange r;
  r.longitude_min_rad = Field(doc, "longitude_min_deg", where, "") * kDeg;
  r.longitude_max_rad = Field(doc, "longitude_max_deg", where, "") * kDeg;
  r.latitude_min_rad = Field(doc, "latitude_min_deg", where, "") * kDeg;
  r.latitude_max_rad = Field(doc, "latitude_max_deg", where, "") * kDeg;
  r.roll_min_rad = Field(doc, "roll_min_deg", where, "") * kDeg;
  r.roll_max_rad = Field(doc, "roll_max_deg", where, "") * kDeg;
  r.distance_min_m = Field(doc, "distance_min_m", where, "");
  r.distance_max_m = Field(doc, "distance_max_m", where, "");
  r.camera = CameraField(doc, where);
  r.Check(where);
  return r;
}

void WritePoseRange(const fs::path& path, const PoseRange& range) {
  range.Check(path.string());
  WriteFileAtomic(path, JsonText(range.ToJson(), 2) + "\n");
}

}  // namespace protofind
