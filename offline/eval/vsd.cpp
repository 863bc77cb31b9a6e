#include "offline/eval/vsd.h"

#include <cmath>

#include "offline/scenes/scene_renderer.h"

namespace protofind {

VsdMetric::VsdMetric(const Mesh& model) {
  SceneObject o;
  o.mesh = model;
  std::vector<SceneObject> objects = {o};
  renderer_ = std::make_unique<SceneRenderer>(std::move(objects));
}

VsdMetric::~VsdMetric() = default;

cv::Mat VsdMetric::DepthMm(const Eigen::Isometry3d& pose_mm, const CameraIntrinsics& camera) const {
  Eigen::Isometry3d pose_m = pose_mm;
  pose_m.translation() /= 1000.0;
  cv::Mat depth = renderer_->Render(pose_m, camera, {}, 0.0, false).depth;  // metres, 0 where the model is not met
  return depth * 1000.0;
}

std::vector<double> VsdMetric::Errors(const Eigen::Isometry3d& estimate_mm, const Eigen::Isometry3d& truth_mm, const CameraIntrinsics& camera,
                                      const cv::Mat& test_depth_mm, double delta_mm, const std::vector<double>& taus_mm) const {
  const cv::Mat est = DepthMm(estimate_mm, camera), gt = DepthMm(truth_mm, camera);
  std::vector<double> cost(taus_mm.size(), 0.0);
  double n = 0;
  const bool has_test = test_depth_mm.size() == est.size();
  for (int y = 0; y < est.rows; ++y) {
    const float* e = est.ptr<float>(y);
    const float* g = gt.ptr<float>(y);
    const float* t = has_test ? test_depth_mm.ptr<float>(y) : nullptr;
    for (int x = 0; x < est.cols; ++x) {
      const float test = t ? t[x] : 0.f;
      const bool ve = e[x] > 0 && (test <= 0 || e[x] - test <= delta_mm), vg = g[x] > 0 && (test <= 0 || g[x] - test <= delta_mm);
      if (!ve && !vg) continue;
      n++;
      const double diff = ve && vg ? std::abs(double(e[x]) - double(g[x])) : INFINITY;
      for (std::size_t i = 0; i < taus_mm.size(); ++i) cost[i] += diff < taus_mm[i] ? 0.0 : 1.0;
    }
  }
  for (double& c : cost) c = n > 0 ? c / n : 1.0;
  return cost;
}

}  // namespace protofind
