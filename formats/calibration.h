#pragma once
// Camera calibration files for match-online:
//  - OpenCV FileStorage (YAML or XML) as calibrateCamera samples and stereo_calib write them:
//    camera_matrix (or K, or M1 for the left camera of intrinsics.yml), distortion_coefficients
//    (or D / D1), image_width and image_height (or width / height). A file without the image
//    size takes it from `fallback_size` (the frames), when given.
//  - ROS camera_info YAML: image_width, image_height, camera_matrix {rows, cols, data},
//    distortion_model (plumb_bob, rational_polynomial or equidistant) and
//    distortion_coefficients {data}.
// Missing or malformed fields (a distortion of a length OpenCV's models do not have, a
// distortion model other than those) give an InputError naming the file and the field.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/camera.h"

namespace protofind {

// The 3x3 camera matrix of `c` as OpenCV's calibration functions take it (CV_64F).
cv::Mat CameraMatrix(const CameraIntrinsics& c);

struct CameraCalibration {
  CameraIntrinsics camera;
  // OpenCV's model, k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]] (4, 5, 8, 12 or 14 numbers:
  // plumb_bob and rational_polynomial), or with `fisheye` the equidistant model's k1 k2 k3 k4;
  // empty or zeros: none.
  std::vector<double> distortion;
  bool fisheye = false;
  bool has_distortion() const;
};

// `path` opened as an OpenCV FileStorage for reading, its root a map of named fields; `kind` (an
// "OpenCV calibration file", an "OpenCV image list") names what it should be in the InputError
// for a file that is not one.
cv::FileStorage OpenFileStorage(const std::filesystem::path& path, const std::string& kind);

CameraCalibration ReadCameraCalibration(const std::filesystem::path& path,
                                        std::optional<std::pair<int, int>> fallback_size = std::nullopt);

// The extrinsics of a stereo pair as OpenCV's stereo_calib writes them (extrinsics.yml: R, T,
// R1, R2, P1, P2, Q), with the left and right intrinsics (intrinsics.yml: M1, D1, M2, D2).
// `units_per_metre` converts T (stated by the user: stereo_calib writes it in the unit of its
// board squares). The baseline must come out between 1 cm and 5 m; otherwise the units are
// wrong and an InputError says so.
struct StereoCalibration {
  CameraCalibration left, right;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity(), R1 = Eigen::Matrix3d::Identity(), R2 = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();  // metres
  Eigen::Matrix<double, 3, 4> P1 = Eigen::Matrix<double, 3, 4>::Zero(), P2 = Eigen::Matrix<double, 3, 4>::Zero();  // P2's translation in metres
  double baseline_m = 0;
  bool rectified = false;  // R1 = R2 = I and no distortion: the images can be used as they are
  // The rectified left camera (from P1) at the images' size.
  CameraIntrinsics rectified_camera() const;
};

// Also a ROS stereo pair: `intrinsics` the left and `extrinsics` the right camera_info (with
// rectification_matrix and projection_matrix; the baseline from the right P[0][3] = -f b).
StereoCalibration ReadStereoCalibration(const std::filesystem::path& intrinsics, const std::filesystem::path& extrinsics, double units_per_metre,
                                        std::pair<int, int> size);

}  // namespace protofind
