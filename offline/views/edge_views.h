#pragma once
// The edges a camera sees of a model (Ulrich et al. PAMI 2012; Klank et al. 2009, III-D): the
// silhouette (contour) edges of the view and the crease edges where faces meet at `crease_deg`
// or more, with every hidden part removed by ray casting against the whole mesh (Embree).
// Edges are sampled along their projection; each sample keeps its image position, the 2D
// gradient direction (normal to the projected edge, polarity free) and its 3D point.
//
// Embree stays inside edge_views.cpp; this header is plain.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "common/camera.h"
#include "common/mesh.h"

namespace protofind {

struct EdgeViewOptions {
  // Faces meeting at this angle or more make an edge, [0, 180]. (One angle of 45 for every model
  // would drop the facets below too, but cost finely meshed models rotation accuracy: README,
  // View packs.)
  double crease_deg = 30.0;
  // Facets: when a model's bends cluster just above crease_deg (a 10-degree band holding at least
  // a tenth of the edge length, four times as much as the bands below and above it: the facets
  // of a low-poly curved surface), its crease angle is raised above the cluster, to at most 50.
  bool skip_facets = true;
  double sample_step_px = 1.0;  // spacing of samples along a projected edge, pixels
  bool ray_packets = true;      // cast visibility rays 16 at a time (same answers, faster)
  bool cull_back_faces = true;  // on closed, orientable parts, skip edges whose faces both turn away
                                // (the same features, fewer rays)
  bool one_per_pixel = true;    // keep each pixel's first visible sample only (dense meshes give
                                // many samples per pixel, most of all on coarse levels)
  void Check() const;
};

struct EdgeFeature {
  Eigen::Vector2f pixel;         // image position (x right, y down), pixels
  float direction_rad = 0;       // gradient direction in [0, pi): normal to the projected edge
  Eigen::Vector3f point_m;       // the sample's point on the model, object frame
  bool silhouette = false;       // from a contour edge (else a crease or a boundary edge)
};

// The model prepared once (edge list, adjacency, the ray-casting scene) for many views.
class EdgeViewRenderer {
 public:
  // InputError for an empty or degenerate mesh.
  EdgeViewRenderer(const Mesh& mesh, const EdgeViewOptions& options = {});
  ~EdgeViewRenderer();
  EdgeViewRenderer(const EdgeViewRenderer&) = delete;
  EdgeViewRenderer& operator=(const EdgeViewRenderer&) = delete;

  // Visible edge samples for one view; `hidden`, when given, receives the candidates that ray
  // casting removed. Thread-safe: views may render in parallel.
  std::vector<EdgeFeature> Render(const Eigen::Isometry3d& camera_from_object, const CameraIntrinsics& camera,
                                  std::vector<EdgeFeature>* hidden = nullptr) const;

  // A shaded picture of the model for the same camera (row-major, width x height): |cos| of the
  // angle between the ray and the surface met, -1 where no surface is met. For debug pictures.
  std::vector<float> Shade(const Eigen::Isometry3d& camera_from_object, const CameraIntrinsics& camera) const;

  // Whether the point (object frame) is seen from the camera centre, nothing else in between.
  bool Visible(const Eigen::Vector3d& point, const Eigen::Vector3d& camera_centre) const;

  std::size_t crease_edges() const;
  // The crease angle used for this model: options.crease_deg, or above its facets (skip_facets).
  double crease_deg() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The crease angle for a model whose two-face edges bend by `bend_deg` (lengths `length`):
// `base_deg`, or when a 10-degree band [b, b + 10) reaching above it holds at least 10% of the
// edge length and four times the bands on either side, b + 12 for the lowest such b of the
// largest band (3 degrees above the cluster's top), at most 50.
double FacetAwareCreaseDeg(const std::vector<double>& bend_deg, const std::vector<double>& length, double base_deg);

// Visibility by testing every triangle (Moller-Trumbore); for tests of the accelerated one.
bool VisibleBruteForce(const Mesh& mesh, const Eigen::Vector3d& point, const Eigen::Vector3d& camera_centre);

}  // namespace protofind
