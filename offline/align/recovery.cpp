#include "offline/align/recovery.h"

#include <chrono>
#include <cmath>

#include "common/random.h"
#include "common/sampling.h"
#include "offline/align/cube_rotations.h"
#include "offline/align/kdtree.h"

namespace protofind {

RecoveryTrial RunRecoveryTrial(const Mesh& mesh, std::uint64_t seed, const RecoveryOptions& o) {
  Rng rng(seed);
  const SurfaceSampler sampler(mesh);
  const auto source = sampler.Sample(o.align.samples, seed * 2 + 1);
  auto target_base = sampler.Sample(o.align.samples, seed * 2 + 2);  // other samples of the same surface
  const AxisBox box = BoundingBox(mesh);
  const double diameter = box.size().norm();

  // The true transform.
  const Eigen::Matrix3d cube = CubeRotations()[rng.Below(24)];
  const Eigen::Vector3d axis = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
  const double extra = rng.Uniform(0, o.max_extra_rotation_deg) * M_PI / 180.0;
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(extra, axis).toRotationMatrix() * cube;
  const double scale = std::exp(rng.Uniform(std::log(o.min_scale), std::log(o.max_scale)));
  const Eigen::Vector3d shift = o.max_shift_ratio * diameter *
                                Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)) / std::sqrt(3.0);
  std::vector<Eigen::Vector3d> target(target_base.size());
  for (std::size_t i = 0; i < target.size(); ++i) {
    // Box-Muller noise, 1% of the (scaled) diameter.
    const double u1 = std::max(1e-12, rng.Uniform()), u2 = rng.Uniform();
    const double r = std::sqrt(-2 * std::log(u1)), t = 2 * M_PI * u2;
    const Eigen::Vector3d n(r * std::cos(t), r * std::sin(t), std::sqrt(-2 * std::log(std::max(1e-12, rng.Uniform()))) * std::cos(2 * M_PI * rng.Uniform()));
    target[i] = scale * (rotation * target_base[i]) + shift + (o.noise_ratio * scale * diameter / std::sqrt(3.0)) * n;
  }

  const auto start = std::chrono::steady_clock::now();
  const AlignmentResult a = AlignPointSets(source, target, o.align);
  RecoveryTrial trial;
  trial.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Judged on the noise-free surface: closest-point distance (fair to symmetric models) and
  // the distance between corresponding points (the same point under both transforms).
  std::vector<Eigen::Vector3d> truth(target_base.size());
  for (std::size_t i = 0; i < truth.size(); ++i) truth[i] = scale * (rotation * target_base[i]) + shift;
  const KdTree tree(truth);
  std::vector<Eigen::Vector3d> moved(source.size());
  double closest = 0, reverse = 0, corresponding = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    moved[i] = a.Apply(source[i]);
    closest += std::sqrt(tree.Nearest(moved[i]).squared_distance);
    corresponding += (moved[i] - (scale * (rotation * source[i]) + shift)).norm();
  }
  const KdTree moved_tree(moved);
  for (const auto& t : truth) reverse += std::sqrt(moved_tree.Nearest(t).squared_distance);
  const double scaled_diameter = scale * diameter;
  // Both ways, so that a model shrunk onto a part of the other cannot pass.
  trial.error_ratio = 0.5 * (closest / double(source.size()) + reverse / double(truth.size())) / scaled_diameter;
  trial.correspondence_ratio = corresponding / double(source.size()) / scaled_diameter;
  const Eigen::Matrix3d delta = a.rotation * rotation.transpose();
  trial.rotation_error_deg = std::acos(std::clamp((delta.trace() - 1) / 2, -1.0, 1.0)) * 180.0 / M_PI;
  trial.scale_error = std::abs(a.scale / scale - 1.0);
  trial.success = trial.error_ratio <= 0.01;
  return trial;
}

}  // namespace protofind
