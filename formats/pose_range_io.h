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
#include <filesystem>

#include "common/camera.h"

namespace protofind {

PoseRange ReadPoseRange(const std::filesystem::path& path);
// Writes the JSON form (through a temporary name).
void WritePoseRange(const std::filesystem::path& path, const PoseRange& range);

}  // namespace protofind
