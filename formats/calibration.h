#pragma once
// Camera calibration files for match-online:
//  - OpenCV FileStorage (YAML or XML) as calibrateCamera samples and stereo_calib write them:
//    camera_matrix (or K, or M1 for the left camera of intrinsics.yml), distortion_coefficients
//    (or D / D1), image_width and image_height (or width / height). A file without the image
//    size takes it from `fallback_size` (the frames), when given.
//  - ROS camera_info YAML: image_width, image_height, camera_matrix {rows, cols, data},
//    distortion_coefficients {data}.
// Missing or malformed fields give an InputError naming the file and the field.
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include "common/camera.h"

namespace protofind {

struct CameraCalibration {
  CameraIntrinsics camera;
  std::vector<double> distortion;  // k1 k2 p1 p2 [k3 ...]; empty or zeros: none
  bool has_distortion() const;
};

CameraCalibration ReadCameraCalibration(const std::filesystem::path& path,
                                        std::optional<std::pair<int, int>> fallback_size = std::nullopt);

}  // namespace protofind
