#pragma once
// Pinhole camera intrinsics and the pose range of a view pack: the camera positions around the
// object that views are built for (HALCON's longitude, latitude, camera roll and distance
// intervals), in the object's frame (Z up). Radians and metres inside; degrees only where a file
// is read or written.
#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <string>

namespace protofind {

struct CameraIntrinsics {
  double fx = 0, fy = 0;  // focal lengths, pixels
  double cx = 0, cy = 0;  // principal point, pixels
  int width = 0, height = 0;  // image size, pixels
  // InputError naming `where` and the field on a camera that cannot be.
  void Check(const std::string& where) const;
  nlohmann::json ToJson() const;
  // The camera of pyramid level `level` (images 2^level times smaller, as cv::pyrDown makes
  // them): the intrinsics scaled about the pixel centres.
  CameraIntrinsics AtLevel(int level) const;
  // The pixel of a point in camera coordinates (z > 0), x right and y down.
  Eigen::Vector2d Project(const Eigen::Vector3d& c) const { return {fx * c.x() / c.z() + cx, fy * c.y() / c.z() + cy}; }
};

struct PoseRange {
  double longitude_min_rad = 0, longitude_max_rad = 0;  // around the object's z axis, from +x
  double latitude_min_rad = 0, latitude_max_rad = 0;    // above the xy-plane, [-pi/2, pi/2]
  double roll_min_rad = 0, roll_max_rad = 0;            // camera roll about its optical axis
  double distance_min_m = 0, distance_max_m = 0;        // camera to object origin
  CameraIntrinsics camera;
  // InputError naming `where` and the field (in the file's own names and units) on a bad range.
  void Check(const std::string& where) const;
  // The file form: degrees, metres, the field names of the config files.
  nlohmann::json ToJson() const;
};

}  // namespace protofind
