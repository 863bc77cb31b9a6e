#pragma once
// Model alignment after Klank, Zia, Beetz (ICRA 2009), section III-C: initial scale from the
// most frequent D2 distance, translation to the statistical centroid, the 24 cube rotations as
// starts, then volumetric ICP on dense area-weighted surface samples from every start, keeping
// the result with the smallest summed distance (the paper's Eqs. 1 and 2).
//
// Beyond the paper: all starts first run a few iterations on a subsample and only the best few
// continue at full density (the same answer, a fraction of the time); the update may refine the
// scale (Umeyama) as well as the pose, within a bound around the D2 estimate; the winner is the
// start with the smallest distance measured both ways (source to target as Eq. 2, and target to
// source), since one-way distance rewards shrinking a model onto a part of the other; and the
// worst `trim` share of correspondences can be left out of each update.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <vector>

#include "common/mesh.h"

namespace protofind {

struct AlignOptions {
  std::size_t samples = 10000;        // area-weighted surface samples per model, [100, 1e7]
  std::size_t coarse_samples = 1000;  // source points used while all 24 starts compete, [50, samples]
  int coarse_iterations = 12;         // ICP iterations per start in that phase
  int refine_starts = 2;              // best starts continued at full density, [1, 24]
  int max_iterations = 60;            // ICP iterations at full density
  double tolerance = 1e-6;            // stop when the mean distance improves by less than this share
  bool estimate_scale = true;         // refine the D2 scale estimate in every update (false: rigid, as the paper)
  double trim = 0.0;                  // share of the farthest correspondences left out of each update, [0, 0.5]
  // The scale may move at most this factor away from the D2 estimate, either way; without a
  // bound, scaling ICP can shrink one model onto a part of the other. [1, 10]
  double max_scale_change = 1.3;
  double overlap_ratio = 0.02;        // a source point overlaps when within this share of the target's diameter
  std::uint64_t seed = 1;             // sampling seed
  void Check() const;                 // UsageError naming the field
  nlohmann::json ToJson() const;
};

struct AlignmentResult {
  // target_point = scale * rotation * source_point + translation
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  double initial_scale = 1.0;   // from the D2 modes
  int start = 0;                // index of the winning cube rotation
  int iterations = 0;           // full-density ICP iterations of the winner
  double mean_distance_m = 0;   // mean distance of the source points to their closest target points
  double rms_distance_m = 0;
  double summed_distance_m = 0; // the paper's Eq. 2 over all source points
  double overlap = 0;           // share of source points within overlap_ratio x target diameter
  double reverse_mean_distance_m = 0;  // target points to their closest aligned source points
  double symmetric_distance_m = 0;     // mean of both directions: what decides between starts
  double target_diameter_m = 0;

  Eigen::Affine3d target_from_source() const;
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
  nlohmann::json ToJson() const;
};

// Aligns the source points to the target points (both area-weighted samples). The answer does
// not depend on the number of threads.
AlignmentResult AlignPointSets(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
                               const AlignOptions& options = {});
// Samples both meshes (InputError on empty or degenerate ones) and aligns them.
AlignmentResult AlignMeshes(const Mesh& source, const Mesh& target, const AlignOptions& options = {});

}  // namespace protofind
