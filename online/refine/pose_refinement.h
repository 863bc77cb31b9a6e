#pragma once
// Least-squares refinement of a 6-DoF pose against the image's edges (in the manner of Ulrich et
// al. PAMI 2012, section 5, and of edge-based trackers such as RAPiD, Harris 1992): the view's
// visible edge points are projected with the current pose; along each point's edge normal the
// nearest image edge of a compatible direction is found (sub-pixel); the pose moves to shrink
// the normal distances (Gauss-Newton on a twist, Tukey weights), a few times with a narrowing
// search. The covariance of the result comes from the weighted normal equations.
#include <Eigen/Geometry>

#include <vector>

#include "common/camera.h"
#include "online/search/gradient_pyramid.h"

namespace protofind {

struct EdgePoint {
  Eigen::Vector3d point_m;  // object frame
  double normal_rad = 0;    // the edge normal's direction in the image at the start pose
  // Object frame: a direction along the edge (EdgeTangent at the pose normal_rad belongs to);
  // zero: derived from normal_rad at the start pose. A refinement that goes on from where another
  // stopped gives it, so that it searches along the same normals.
  Eigen::Vector3d tangent_m = Eigen::Vector3d::Zero();
};

// The 3D direction (object frame), across the viewing ray, that projects under `pose` onto the
// image edge tangent of an edge point with normal `normal_rad` there, one pixel long.
Eigen::Vector3d EdgeTangent(const CameraIntrinsics& k, const Eigen::Isometry3d& pose, const Eigen::Vector3d& point_m, double normal_rad);

// Edge points as the refinement projects them: object-frame positions and 3D edge tangents
// (EdgePoint::tangent_m, or EdgeTangent at the start pose), one array per coordinate.
struct EdgeColumns {
  std::vector<double> x, y, z, tx, ty, tz;
  std::size_t size() const { return x.size(); }
  void Add(const Eigen::Vector3d& point, const Eigen::Vector3d& tangent);
  void Resize(std::size_t n);
  void Set(std::size_t i, const Eigen::Vector3d& point, const Eigen::Vector3d& tangent);
};

// Where EdgeColumns' points [begin, begin + count) fall under a pose, count <= kSize: camera point
// c, pixel u, the image edge normal n (the projected tangent turned a quarter, unit length) and
// a = du^T n, the residual's derivative by the camera point (du: d pixel / d c); ok[i] is 0
// behind the camera or where the edge is seen end-on (the other fields are then meaningless).
struct ProjectedEdges {
  static constexpr std::size_t kSize = 128;
  alignas(32) double cx[kSize], cy[kSize], cz[kSize], ux[kSize], uy[kSize], nx[kSize], ny[kSize], ax[kSize], ay[kSize], az[kSize];
  alignas(32) unsigned char ok[kSize];
};

// Projects points [begin, begin + count) of `points` under `pose` into `out`, with AVX2 four at a
// time where the processor has it and `simd` is true: the same numbers to the bit either way (the
// operations and their order are the same; Eigen's order for pose * p and pose.linear() * t).
void ProjectEdges(const CameraIntrinsics& k, const Eigen::Isometry3d& pose, const EdgeColumns& points, std::size_t begin, std::size_t count,
                  ProjectedEdges* out, bool simd = true);

struct RefineOptions {
  int iterations = 10;
  double search_px = 6;    // first search range along the normal; halves down to 2
  double min_cos = 0.85;   // |cos| between the image gradient and the edge normal
  double tukey_px = 2.5;   // Tukey's c: residuals beyond it do not count
  // Once the search range is down to 2 px, Tukey's c narrows by 0.6 an iteration down to this
  // (0: it stays tukey_px). Edges found a pixel or two off the projected ones pull the pose, and
  // beside an object among clutter there are more of them outside it than inside: a wide c
  // biases the distance short (refined from the true pose of the bench's YCB mug: 0.36% at
  // c 2.5, 0.10% at 1).
  double final_tukey_px = 0;
  // Where the edge is along the normal, to sub-pixel: the parabola through the magnitudes
  // interpolated at the points one pixel apart along it (true), or read at the pixels nearest to
  // them (false: a point can then sit up to half a pixel off its edge with no pull, most of all
  // along the rows and columns; but it ranked the matches better: the recall bench's sum of
  // eight 6.33 with the interpolation everywhere against 6.73). With it, compatible edges on both
  // sides at the same whole-pixel distance go by their interpolated places (the nearer wins);
  // without it the negative side's does. The normals' angles are in [0, pi), so that rule pulls
  // the pose one way: in the polish (PolishOptions) the bench_match frames' median rotation error
  // went 0.25 -> 0.21 degrees, translation 0.11 -> 0.10% of the distance (90th percentile 0.26 ->
  // 0.22%), the recall bench's unoccluded YCB mug 0.23 -> 0.20% (p90 0.62 -> 0.51%), its hidden one
  // 0.72 -> 0.62 degrees, the others the same or better; the detections' scores are the polish's
  // input's, so recall is the same.
  bool interpolate = false;
  // Done once the search range is down to 2 px and an iteration moves no point further than
  // this (steps of a few hundredths of a pixel go on for ever: the edge search's whole pixels).
  double converged_px = 0.05;
};

// The options that go on with a refinement stopped after `done` of `o`'s iterations: the search
// range it had narrowed to and the iterations it had left (with the points' tangents from its
// start pose, EdgePoint::tangent_m, the same steps as one refinement). Tukey's c is carried only
// as the search range sets it: with final_tukey_px, its narrowing starts over.
RefineOptions ContinuedAfter(const RefineOptions& o, int done);

// RefinedPose::place_score's power of |cos|. Refined onto an object's contours, the points sit on
// edges of their own direction; refined onto clutter (a stool's legs and top taken for a mug, a
// checkered box), most find an edge within the edge search's min_cos (0.85, 32 degrees) but few
// one of their direction: Steger's mean |cos| still gives such a pose 0.70-0.76, more than the
// partly hidden object's 0.64-0.72, whose hidden points count 0. So the places compete on a score
// that counts a point in full only when it agrees to a few degrees (|cos|^16: 0.78 at 10 degrees,
// 0.37 at 20, 0.1 at 30); not the views and turns of one place, whose telling points (a mug's
// handle) are thin and agree less sharply (ChooseDetections, RefineKeptRivals). A detection is
// reported only from kDefaultMinPlaceScore of it, well under its own objects' place scores. On
// fresh 300-frame hidden sets (seeds 31 / 23), recall at MSPD <= 10 px for YCB mug, generated mug,
// teapot, pitcher went 0.850 / 0.843, 0.840 / 0.853, 0.940 / 0.963, 0.907 / 0.937 -> 0.867 /
// 0.887, 0.853 / 0.867, 0.947 / 0.963, 0.917 / 0.950; false positives per 100 frames summed 40.4 /
// 37.3 -> 35.0 / 29.3. With the place score deciding among the views of one place
// too, seed 31 summed 3.577 and the recall bench's unoccluded YCB mug lost a frame to a turn 15
// degrees off. Powers 2 / 4 / 8 / 32 (that way, seed 31): 3.547 / 3.561 / 3.563 / 3.574 against
// 16's 3.577 (3.537 before).
inline constexpr int kPlaceScorePower = 16;

struct RefinedPose {
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();  // rx ry rz (rad), tx ty tz (m), camera frame
  double rms_px = 0;       // of the points that count
  int inliers = 0;
  double score = 0;        // Steger's score of the points at the refined pose
  // The same mean with each point's |cos| raised to kPlaceScorePower: what tells an object from
  // clutter at another place (ChooseDetections, KeptRivals, RefineKeptRivals).
  double place_score = 0;
  bool converged = false;  // stopped by converged_px before the last iteration
};

// `level` is the full-resolution gradient image (camera `k`).
RefinedPose RefinePose(const std::vector<EdgePoint>& points, const GradientLevel& level, const CameraIntrinsics& k, const Eigen::Isometry3d& start,
                       const RefineOptions& options = {});

}  // namespace protofind
