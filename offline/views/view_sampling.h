#pragma once
// Where the views of a pack are taken from (Ulrich et al. PAMI 2012, section 3): camera
// positions over the pose range, so dense that neighbouring views differ by about `pixel_step`
// pixels at the pyramid level they serve; each coarser level halves the density, and every view
// knows its parent on the next coarser level (the view hierarchy). Distances are sampled in
// shells; a far shell needs fewer viewpoints than a near one, since the same rotation moves the
// model's image less there.
//
// Camera roll is left to the 2D search: views are built with roll 0 and the matcher searches the
// in-plane rotation over [roll_min, roll_max], since an in-plane rotation changes no edge but its
// position and direction.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "common/camera.h"

namespace protofind {

struct ViewSamplingOptions {
  double pixel_step = 1.0;  // largest edge displacement between neighbouring views at their level, pixels
  int levels = 4;           // pyramid levels, [1, 8]
  int finest_level = 0;     // levels below this are not sampled (they are the largest), [0, levels)
  void Check() const;
};

struct ViewPose {
  double longitude_rad = 0, latitude_rad = 0, distance_m = 0;
  // Camera looking at the object origin, image x to the right and y down, roll 0 (the object's
  // +z as close to image-up as the view allows).
  Eigen::Isometry3d camera_from_object() const;
};

struct ViewLevel {
  int level = 0;
  double angle_step_rad = 0;     // between neighbouring viewpoints at the nearest distance
  double distance_ratio = 1;     // between the two nearest distances
  std::vector<ViewPose> views;
  std::vector<int> parent;       // index into the next coarser level; -1 on the coarsest
};

// `object_radius_m`: radius of the sphere around the object origin holding the model. UsageError
// for bad options or a radius <= 0. The result holds levels finest_level .. levels - 1, finest
// first.
std::vector<ViewLevel> SampleViews(const PoseRange& range, double object_radius_m, const ViewSamplingOptions& options = {});
// The number of views SampleViews makes on `level`, without making them.
std::size_t CountViews(const PoseRange& range, double object_radius_m, const ViewSamplingOptions& options, int level);

}  // namespace protofind
