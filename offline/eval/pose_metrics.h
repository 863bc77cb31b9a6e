#pragma once
// Pose errors of the BOP benchmark (Hodan et al., "BOP Challenge 2020 on 6D Object
// Localization", section 2.2) and the classic ones (Hinterstoisser et al. 2012):
//   MSSD = min over symmetries S of max over model points x of |P_est x - P_gt S x|   (mm)
//   MSPD = the same in the image: max pixel distance of the projections                (px)
//   ADD  = mean |P_est x - P_gt x|;  ADD-S = mean over x of the closest P_gt y         (mm)
// plus rotation (degrees, the smallest over symmetries) and translation (mm) errors.
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "common/camera.h"

namespace protofind {

struct ModelForMetrics {
  std::vector<Eigen::Vector3d> points_mm;  // model vertices (a subsample), millimetres
  double diameter_mm = 0;
  std::vector<Eigen::Isometry3d> symmetries;  // always holds the identity first
};

// Continuous symmetry about `axis` through `offset` (mm), discretised as BOP does: the point
// farthest from the axis moves at most 1% of the diameter between steps.
std::vector<Eigen::Isometry3d> DiscretiseContinuousSymmetry(const Eigen::Vector3d& axis, const Eigen::Vector3d& offset_mm,
                                                            const std::vector<Eigen::Vector3d>& points_mm, double diameter_mm);

struct PoseErrors {
  double mssd_mm = 0, mspd_px = 0, add_mm = 0, adds_mm = 0, rotation_deg = 0, translation_mm = 0;
};

class PoseMetrics {
 public:
  explicit PoseMetrics(ModelForMetrics model);
  ~PoseMetrics();
  // Poses map model points (mm) into the camera (mm).
  PoseErrors Errors(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth, const CameraIntrinsics& camera) const;
  const ModelForMetrics& model() const { return model_; }

 private:
  ModelForMetrics model_;
  struct Nearest;
  std::unique_ptr<Nearest> nearest_;
};

}  // namespace protofind
