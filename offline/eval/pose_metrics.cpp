#include "offline/eval/pose_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "offline/align/kdtree.h"

namespace protofind {

struct PoseMetrics::Nearest {
  KdTree tree;
};

std::vector<Eigen::Isometry3d> DiscretiseContinuousSymmetry(const Eigen::Vector3d& axis, const Eigen::Vector3d& offset_mm,
                                                            const std::vector<Eigen::Vector3d>& points_mm, double diameter_mm) {
  const Eigen::Vector3d a = axis.normalized();
  double r = 0;
  for (const auto& p : points_mm) {
    const Eigen::Vector3d v = p - offset_mm;
    r = std::max(r, (v - v.dot(a) * a).norm());
  }
  const int steps = std::max(1, int(std::ceil(2 * M_PI * r / (0.01 * std::max(diameter_mm, 1e-9)))));
  std::vector<Eigen::Isometry3d> out;
  for (int k = 0; k < std::min(steps, 3600); ++k) {
    Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
    s.linear() = Eigen::AngleAxisd(2 * M_PI * k / std::min(steps, 3600), a).toRotationMatrix();
    s.translation() = offset_mm - s.linear() * offset_mm;
    out.push_back(s);
  }
  return out;
}

PoseMetrics::PoseMetrics(ModelForMetrics model) : model_(std::move(model)) {
  if (model_.points_mm.empty()) throw InputError("pose metrics: the model has no points");
  if (model_.symmetries.empty() || !model_.symmetries.front().matrix().isIdentity(1e-12)) {
    model_.symmetries.insert(model_.symmetries.begin(), Eigen::Isometry3d::Identity());
  }
  nearest_ = std::make_unique<Nearest>(Nearest{KdTree(model_.points_mm)});
}

PoseMetrics::~PoseMetrics() = default;

PoseErrors PoseMetrics::Errors(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt, const CameraIntrinsics& k) const {
  PoseErrors e;
  std::vector<Eigen::Vector3d> moved(model_.points_mm.size());
  std::vector<Eigen::Vector2d> moved_px(model_.points_mm.size());
  for (std::size_t i = 0; i < moved.size(); ++i) {
    moved[i] = est * model_.points_mm[i];
    moved_px[i] = k.Project(moved[i]);
  }
  e.mssd_mm = e.mspd_px = e.rotation_deg = std::numeric_limits<double>::infinity();
  for (const auto& s : model_.symmetries) {
    const Eigen::Isometry3d g = gt * s;
    double mssd = 0, mspd = 0;
    for (std::size_t i = 0; i < moved.size(); ++i) {
      const Eigen::Vector3d q = g * model_.points_mm[i];
      mssd = std::max(mssd, (moved[i] - q).norm());
      mspd = std::max(mspd, (moved_px[i] - k.Project(q)).norm());
    }
    e.mssd_mm = std::min(e.mssd_mm, mssd);
    e.mspd_px = std::min(e.mspd_px, mspd);
    const double c = std::clamp(((est.linear().transpose() * g.linear()).trace() - 1) / 2, -1.0, 1.0);
    e.rotation_deg = std::min(e.rotation_deg, std::acos(c) * 180 / M_PI);
  }
  // ADD and ADD-S against the true pose itself.
  const Eigen::Isometry3d gt_inv = gt.inverse();
  double add = 0, adds = 0;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    add += (moved[i] - gt * model_.points_mm[i]).norm();
    adds += std::sqrt(nearest_->tree.Nearest(gt_inv * moved[i]).squared_distance);
  }
  e.add_mm = add / double(moved.size());
  e.adds_mm = adds / double(moved.size());
  e.translation_mm = (est.translation() - gt.translation()).norm();
  return e;
}

}  // namespace protofind
