#pragma once
// Metric scale from a rectified stereo pair (Klank et al. ICRA 2009, III-D4): a model from a
// database rarely has the real object's size, so a monocular match sits at the wrong distance.
// The matched model's edges are searched again in the right image along their rows; with the
// edge points' disparity d (at their mean depth z_m under the monocular pose), the true depth is
// b f / d and the scale factor s = b f / (d z_m): the object is s times the model, and the pose's
// translation is s times the monocular one (the rotation stays).
#include <Eigen/Geometry>

#include <vector>

#include "common/camera.h"
#include "online/search/gradient_pyramid.h"

namespace protofind {

struct StereoScale {
  bool ok = false;
  double disparity_px = 0;  // at the edge points' mean depth
  double scale = 1, scale_sigma = 0;
  double score = 0;          // Steger's score of the edges in the right image at the best disparity
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();  // the scaled pose
};

struct StereoScaleOptions {
  double scale_min = 0.5, scale_max = 2.0;  // of the true size against the model's
  double step_px = 0.25;
  double min_score = 0.5;
};

// `points` in the object frame with their edge normals' image angles under `left_pose`;
// `right` is the right image's full-resolution gradients; `k` the rectified camera.
StereoScale MeasureStereoScale(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& normal_angles,
                               const Eigen::Isometry3d& left_pose, const GradientLevel& right, const CameraIntrinsics& k, double baseline_m,
                               const StereoScaleOptions& options = {});

}  // namespace protofind
