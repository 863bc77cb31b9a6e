#pragma once
// Whether a pose leaves the space in front of the camera free where the frame's depth says it is:
// the test an edge score cannot make. A mug whose handle is hidden behind an occluder matches the
// image's edges as well turned with the handle out over the table, whose handle edges find no
// image edges there either (the score leaves them out of the mean as unmatched, as it does the
// truly hidden ones). The depth tells the two apart: where the turned handle would be, the frame
// sees the table behind it, which the handle would hide; behind the occluder it sees the occluder
// in front of it, which hides the handle. A point of the model is "seen through" when the depth
// the frame measures at its pixel lies clearly behind it.
//
// The depth is a map aligned with the (undistorted) frame, from an RGB-D camera (match-online
// --depth); a stereo pair's would do as well where it holds (OpenCV's semi-global matching did not
// on the recall bench's plain mugs: see the issue notes). The pose may be at the model's size
// rather than the object's (a monocular match): the points' depths are scaled to the measured ones
// first, so that only the shape's depths are compared.
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <vector>

#include "common/camera.h"
#include "online/refine/pose_refinement.h"

namespace protofind {

// A frame's depth as the test reads it. `depth`: CV_32F metres, 0 for unknown. `nearest`: per
// pixel, the nearest (smallest) known depth within kNearestDepthPx (a square window), 0 where the
// window has none: a model edge point on the object's outline sits on the boundary between the
// object and what is behind it, and the window lets it see the object's side.
// `noise_m`: the depth's noise (a standard deviation, at the objects' distance), twice which
// widens the test's margin (FreeSpaceOptions::margin_m).
struct DepthFrame {
  cv::Mat depth, nearest;
  double noise_m = 0;
  bool empty() const { return depth.empty(); }
};
constexpr int kNearestDepthPx = 2;
// InputError unless `depth_m` is one channel of 32-bit floats; non-finite or negative values are unknown.
DepthFrame MakeDepthFrame(const cv::Mat& depth_m, int radius_px = kNearestDepthPx, double noise_m = 0);

struct FreeSpaceOptions {
  // A point is seen through when the measured depth exceeds its own (scaled) by more than this
  // much plus `margin_share` of it. A mug's handle stands 2-3 cm off its body: turned towards the
  // camera it hides the body that the frame sees, by that much. On the recall bench's hidden sets
  // with the renderer's depth, the true poses had no point seen through at 8 mm + 0.5%; with
  // Gaussian noise of 1.5 and 4 mm at 0.7 m (0.003 and 0.008 z^2) and half the pixels by a depth
  // edge lost, recall summed 3.690 -> 3.680 / 3.679 for 17.3 -> 18.7 / 17.9 false positives per
  // 100 frames; at 1 cm (0.02 z^2) 3.553 (the teapot 0.953 -> 0.850: its true poses seen through),
  // and with that noise stated (DepthFrame::noise_m, of which twice comes to the margin: 28 mm)
  // 3.613 for 26.7 false positives (without depth: 3.584, 35.0).
  double margin_m = 0.008;
  double margin_share = 0.005;
  // The object's size over the model's (the pose's depths times it are the object's); 0: measured
  // from the depth (CheckFreeSpace) within [scale_min, scale_max] (StereoScaleOptions' range):
  // unbounded, a view of the wall where the object is not agrees with an object four times the
  // model's size standing at the wall. Measured even where the model has the object's size: on
  // the recall bench's hidden sets (true size) the scale fixed at 1 lost 0.047 of recall summed
  // and added 5.7 false positives per 100 frames (a pose 1-2% off in distance is seen through,
  // or a wrong one hides).
  double scale = 0;
  double scale_min = 0.5, scale_max = 2.0;
};

struct FreeSpace {
  int tested = 0;        // points inside the image with a known depth
  int seen_through = 0;  // of those, where the measured surface lies behind the point
  double scale = 1;      // measured over model depth where most tested points agree (see CheckFreeSpace)
  double share() const { return tested > 0 ? double(seen_through) / tested : 0; }
};

// `points` under `pose` (camera `k`) against `depth` (of k's size). The scale, unless given: the
// ratio of measured to model depth where most points agree (the densest window of 2%), not their
// median (an occluder in front of a third of the points pulls it nearer, and then the object's own
// points look seen through). Only the points whose own pixel's depth is not behind the window's
// nearest vote, with their own pixel's depth: an outline point's pixel sees past the object half
// the time, and the window's nearest sees a round body's own front 1-2 cm nearer (a teapot's points
// then agreed more on a scale 3% short than on the true one). Where no point's ratio lies within
// the options' range, the scale is its largest (the least seen through). A flat object has no
// depth of its own to measure: seen half over a wall behind it, a larger one at the wall agrees as
// well; and the outline of a round body lies at about one depth, so that a teapot's edge points can
// agree with a flat wall up to twice as far as its pose (a larger teapot standing there) where its
// crease, spout and handle points do not tell it.
FreeSpace CheckFreeSpace(const std::vector<EdgePoint>& points, const Eigen::Isometry3d& pose, const CameraIntrinsics& k, const DepthFrame& depth,
                         const FreeSpaceOptions& options = {});

}  // namespace protofind
