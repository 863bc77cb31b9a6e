#pragma once
// A small ray tracer (Embree) for test scenes with known poses: textured, shaded surfaces lit by
// a few directional lights with shadows, and per pixel the depth and the id of the object seen.
// Embree stays inside scene_renderer.cpp.
#include <opencv2/core.hpp>

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "common/camera.h"
#include "common/mesh.h"

namespace protofind {

struct SceneObject {
  Mesh mesh;                                             // in its own frame
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();
  Eigen::Vector3f albedo{0.7f, 0.7f, 0.7f};             // linear RGB
  int texture = 0;                                       // 0 speckled, 1 wood stripes, 2 checker
  double texture_scale_m = 0.01;                         // size of the texture's pattern
  int id = 0;                                            // reported in the id image; >= 0
};

struct Light {
  Eigen::Vector3d direction_to_light;  // world frame
  double intensity = 1.0;
};

struct RenderedImages {
  cv::Mat colour;  // CV_32FC3, linear RGB in [0, 1+]
  cv::Mat depth;   // CV_32F, metres along the optical axis; 0 where nothing is met
  cv::Mat ids;     // CV_32S, the object's id; -1 where nothing is met
};

class SceneRenderer {
 public:
  // InputError for an empty or degenerate mesh.
  explicit SceneRenderer(std::vector<SceneObject> objects);
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // Pixel centres at integer coordinates (x right, y down). Rows render in parallel; the
  // result does not depend on the thread count.
  RenderedImages Render(const Eigen::Isometry3d& camera_from_world, const CameraIntrinsics& camera, const std::vector<Light>& lights,
                        double ambient = 0.25, bool shade = true) const;

  const std::vector<SceneObject>& objects() const { return objects_; }

 private:
  struct Impl;
  std::vector<SceneObject> objects_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace protofind
