#pragma once
// Metric scale from a rectified stereo pair (Klank et al. ICRA 2009, III-D4): a model from a
// database rarely has the real object's size, so a monocular match sits at the wrong distance.
// The disparity d of the matched object between the left and right image gives its true depth
// b f / d; with the edge points' mean depth z_m under the monocular pose, the scale factor is
// s = b f / (d z_m): the object is s times the model, and the pose's translation is s times the
// monocular one (the rotation stays).
//
// Two measurements of d, both made and compared:
//  - edges: the model's edge points under the left pose are searched again in the right image
//    along their rows: first the best common shift (Steger's score over the plausible scale range),
//    then each point's edge located to a fraction of a pixel in both images (the gradient
//    magnitude's peak along the row, orientation compatible), each point's disparity brought to the
//    mean depth, and a robust mean of them. Vertical-ish edges only: an edge along the row says
//    nothing about disparity.
//  - ncc: the grey values inside the object's outline (the convex hull of its projected edge
//    points, shrunk so that the background stays out) correlated along the row (normalised
//    cross-correlation, peak interpolated). Textured surfaces lie in front of the edge points'
//    mean depth, by up to the object's depth extent, and that uncertainty is part of its sigma.
// The result is the measurement with the smaller sigma among those that succeeded.
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "common/camera.h"
#include "online/refine/pose_refinement.h"
#include "online/search/gradient_pyramid.h"

namespace protofind {

struct DisparityEstimate {
  bool ok = false;
  double disparity_px = 0;  // at the edge points' mean depth
  double sigma_px = 0;
  double quality = 0;       // edges: Steger score x inlier share; ncc: correlation at the peak
  int samples = 0;          // edge points used, or pixels correlated
};

struct StereoScale {
  bool ok = false;
  std::string method;       // "edges" or "ncc": the one used
  std::string failure;      // why not ok
  double disparity_px = 0;  // at the edge points' mean depth
  double disparity_sigma_px = 0;
  double scale = 1, scale_sigma = 0;
  double depth_m = 0;       // stereo depth of the edge points' mean (b f / d)
  double score = 0;         // Steger's score of the edges in the right image at the best common shift
  DisparityEstimate edges, ncc;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();  // the scaled pose
};

struct StereoScaleOptions {
  double scale_min = 0.5, scale_max = 2.0;  // of the true size against the model's
  double step_px = 0.25;                    // of the common-shift scan
  double min_score = 0.5;                   // of the edges at the best common shift
  double min_ncc = 0.6;                     // correlation at the NCC peak
};

// One rectified pair: full-resolution gradients and grey images of both sides.
struct StereoFrame {
  GradientLevel left, right;
  cv::Mat left_grey, right_grey;  // CV_8U
};

// `points`: the matched view's edge points with their normals' image angles under `left_pose`;
// `k` the rectified left camera; `baseline_m` the pair's baseline.
StereoScale MeasureStereoScale(const std::vector<EdgePoint>& points, const Eigen::Isometry3d& left_pose, const StereoFrame& frame, const CameraIntrinsics& k, double baseline_m,
                               const StereoScaleOptions& options = {});

}  // namespace protofind
