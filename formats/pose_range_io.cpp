#include "formats/pose_range_io.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "common/error.h"
#include "common/files.h"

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
  if (!obj[key].is_number()) throw InputError(where + ": field '" + prefix + key + "' must be a number, found " + obj[key].dump());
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

}  // namespace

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
  if (!doc.contains("camera") || !doc["camera"].is_object()) {
    throw InputError(where + ": field 'camera' is missing or not an object {fx, fy, cx, cy, width, height}");
  }
  const auto& cam = doc["camera"];
  RefuseUnknown(cam, {"fx", "fy", "cx", "cy", "width", "height"}, where, "camera.");
  r.camera.fx = Field(cam, "fx", where, "camera.");
  r.camera.fy = Field(cam, "fy", where, "camera.");
  r.camera.cx = Field(cam, "cx", where, "camera.");
  r.camera.cy = Field(cam, "cy", where, "camera.");
  r.camera.width = WholeNumber(Field(cam, "width", where, "camera."), where, "camera.width");
  r.camera.height = WholeNumber(Field(cam, "height", where, "camera."), where, "camera.height");
  r.Check(where);
  return r;
}

void WritePoseRange(const fs::path& path, const PoseRange& range) {
  range.Check(path.string());
  WriteFileAtomic(path, range.ToJson().dump(2) + "\n");
}

}  // namespace protofind
