#pragma once
// Visible surface discrepancy (Hodan et al., "On evaluation of 6D object pose estimation",
// ECCV workshops 2016; BOP 2019): the model's depth rendered at the estimated and at the true
// pose; each one's visible part is where it lies no more than delta behind the test image's
// depth (or the test depth is missing); over the union of the two visible parts, the share of
// pixels where only one is visible or their depths differ by tau or more. A pose that shows the
// same surface as the truth scores 0 whatever the model hides: a mug turned with its handle out of
// sight costs only the pixels where the turn shows.
#include <opencv2/core.hpp>

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "common/camera.h"
#include "common/mesh.h"

namespace protofind {

class SceneRenderer;

class VsdMetric {
 public:
  explicit VsdMetric(const Mesh& model);  // the model in metres, its own frame
  ~VsdMetric();
  // Poses map the model into the camera, in millimetres; `test_depth_mm` is the image's depth
  // (CV_32F, 0 where unknown). One error in [0, 1] per tau of `taus_mm`.
  std::vector<double> Errors(const Eigen::Isometry3d& estimate_mm, const Eigen::Isometry3d& truth_mm, const CameraIntrinsics& camera,
                             const cv::Mat& test_depth_mm, double delta_mm, const std::vector<double>& taus_mm) const;

 private:
  cv::Mat DepthMm(const Eigen::Isometry3d& pose_mm, const CameraIntrinsics& camera) const;
  std::unique_ptr<SceneRenderer> renderer_;
};

}  // namespace protofind
