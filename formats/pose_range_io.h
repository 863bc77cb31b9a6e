#pragma once
// Pose range files (JSON or YAML, by extension): the direct form of build-views' --pose-range.
//
//   longitude_min_deg: -180   longitude_max_deg: 180
//   latitude_min_deg: 10      latitude_max_deg: 60
//   roll_min_deg: -10         roll_max_deg: 10
//   distance_min_m: 0.5       distance_max_m: 1.2
//   camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
//
// Every field is required; unknown fields are refused (a misspelt field must not silently fall
// back to a default). Errors name the file and the field.
//
// The world form (recognised by its `places` field) describes where the object may stand and
// where the robot's camera is, in a world frame with Z up, and the pose range is derived from it:
//
//   camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
//   camera_position_m: [0, 0, 1.3]        camera_look_at_m: [0.8, 0, 0.75]
//   places:                                # boxes the object's base may be in
//     - {name: table, min_m: [0.6, -0.4, 0.75], max_m: [1.0, 0.4, 0.75]}
//   position_uncertainty_m: 0.05           # optional (0): widens the boxes in x and y
//   tilt_uncertainty_deg: 3                # optional (0): widens latitude and roll
//   distance_margin: 0.2                   # optional (0.2): the model's scale is not the object's
//   object_height_m: 0.1                   # optional (0): views look at the object's middle
//
// Longitude is the full circle (a standing object may be turned any way); latitude, roll and
// distance span what the camera sees of the places (roll: the angle from image-up to the object's
// +z in the picture, positive towards image-right) (points outside its picture are not counted);
// the distance interval is [min / (1 + margin), max * (1 + margin)].
#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "common/camera.h"

namespace protofind {

struct WorldPlace {
  std::string name;
  Eigen::Vector3d min_m, max_m;
};

struct WorldDescription {
  CameraIntrinsics camera;
  Eigen::Vector3d camera_position_m = Eigen::Vector3d::Zero(), camera_look_at_m = Eigen::Vector3d::UnitX();
  std::vector<WorldPlace> places;
  double position_uncertainty_m = 0, tilt_uncertainty_deg = 0, distance_margin = 0.2, object_height_m = 0;
};

// InputError naming `where` and the field.
WorldDescription ReadWorldDescription(const nlohmann::json& doc, const std::string& where);
PoseRange DerivePoseRange(const WorldDescription& world, const std::string& where);

// Either form.
PoseRange ReadPoseRange(const std::filesystem::path& path);
// The direct form as JSON (what PoseRange::ToJson writes, and what a view pack stores).
PoseRange PoseRangeFromJson(const nlohmann::json& doc, const std::string& where);
// Writes the JSON form (through a temporary name).
void WritePoseRange(const std::filesystem::path& path, const PoseRange& range);

}  // namespace protofind
