#pragma once
// Pyramid shape-based search of view packs in a camera frame (Ulrich et al., "Combining
// scale-space and similarity-based aspect graphs for fast 3D object recognition", PAMI 2012;
// Steger's similarity measure; the top-level scan with quantised orientations and spread
// response maps of Hinterstoisser et al., "Gradient response maps for real-time detection of
// textureless objects", PAMI 2012).
//
// The score of a view at an image position and in-plane rotation is the mean, over the view's
// edge features, of |cos| of the angle between the model's and the image's gradient direction
// (polarity ignored; image gradients under the contrast threshold count 0). Every view of the
// top level is scanned at every second position (the spread covers the pixel between) and every
// rotation step of the pack's roll range with response maps; each candidate is then tracked down
// the pyramid through the view hierarchy (children of the view, neighbouring rotations inside the
// roll range, a hill climb over pixels) to the finest stored level, where the strongest places
// are compared with the nearest views, and below it with that view's features scaled, down to
// the full image.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/camera.h"
#include "formats/view_pack.h"
#include "online/search/gradient_pyramid.h"
#include "online/search/view_index.h"

namespace protofind {

struct SearchOptions {
  double min_score = 0.5;     // [0, 1] (HALCON's default too)
  double greediness = 0.8;    // [0, 1]: 0 scores every feature; 1 stops as soon as the score can no longer be reached, betting on the rest
  int num_matches = 1;        // per model; 0: all above min_score
  double max_overlap = 0.5;   // bounding-box IoU above which the weaker of two matches is dropped
  float min_contrast = 10.f;  // image gradient magnitude under which a pixel has no direction
  int levels = 0;             // pyramid levels to use; 0: those of the pack
  double roll_min_rad = 0, roll_max_rad = 0;  // in-plane rotation range; both 0: the pack's
  int candidates = 64;        // top-level candidates tracked down, per model
  // The scan starts on the coarsest stored level whose views' median radius reaches this
  // (the recall bench's mug packs scan on a level of median 7.4-7.6 px, their views 5-10 px:
  // with the samples scored exactly one level finer, a place that small is still found; 8 put
  // the bench_match pack, 7.1 px there, on the next finer level, for 25-30% of match-online's
  // time and no recall: 360 frames of the YCB and a generated mug at 0.6-0.67 m, unoccluded and
  // 25% hidden, 331 against 330 found. Smaller loses: the YCB mug at 0.68-0.76 m, 6.2 px on its
  // coarsest level, 60 + 60 frames: 112 -> 108 found scanning there; at 0.645-0.715 m, 6.6 px,
  // 115 -> 115 but one unoccluded frame lost)
  float min_top_radius_px = 7;
  double max_top_scan = 5e9;    // unless scanning that level (features x pixels, one roll step) costs more than this
  int per_place = 8;          // of them, at most this many near one place (views the top level cannot tell apart)
  int more_places = 16;       // and before the final choice, the best of this many further places, one each (a partly hidden object)
  int place_views = 16;       // the strongest this many places of those tracked are also tried with every top-level view (PlaceViews)
  // Narrowing of the pose range at search time (see PoseNarrowing): `narrow` for every model,
  // or per model (index into SearchModels::models) where `per_model` has an active entry.
  struct PoseNarrowing {
    cv::Rect2d region;  // object centres only inside (full-resolution pixels); empty: anywhere
    double distance_min_m = 0, distance_max_m = 0;  // views at distances inside; both 0: any
    Eigen::Vector3d view_direction = Eigen::Vector3d::UnitZ();  // object -> camera, object frame
    double max_view_angle_rad = 0;                  // views within this of view_direction; 0: any
    double roll_min_rad = 0, roll_max_rad = 0;      // intersected with the roll range when not both 0
    // With `box`: views seen from inside a longitude and latitude range (radians, as build-views'
    // pose ranges: longitude about the object's +z from +x, taken mod 2 pi from longitude_min;
    // latitude above its xy-plane).
    bool box = false;
    double longitude_min_rad = 0, longitude_max_rad = 0, latitude_min_rad = 0, latitude_max_rad = 0;
    bool narrows_views() const { return distance_max_m > 0 || max_view_angle_rad > 0 || box; }
    bool active() const { return !region.empty() || roll_min_rad != 0 || roll_max_rad != 0 || narrows_views(); }
    // To the views and rolls of a pose range (its longitudes, latitudes, distances and rolls;
    // not its camera).
    static PoseNarrowing Within(const PoseRange& range);
  };
  PoseNarrowing narrow;
  std::vector<PoseNarrowing> per_model;
  void Check() const;
  // The scalar options, by the names of match-online's flags (for records of how a run was made).
  nlohmann::json ToJson() const;
};

// A view pack prepared for searching: per model and stored level, the views with their features
// relative to the projected object centre.
class SearchModels {
 public:
  // InputError when the pack's content does not make sense for searching.
  explicit SearchModels(const ViewPack& pack, const std::string& where);
  // A view's feature: its edge direction and 3D point; its offset in the image is in the view's
  // columns (dx, dy at the same index).
  struct Feature {
    float angle;         // [0, pi)
    Eigen::Vector3f point_m;  // object frame
  };
  // Features as ScoreAt reads them, eight at a time: offsets (level pixels, relative to the object
  // centre's projection) and normals in separate arrays, padded to a multiple of kScoreLanes with
  // features of zero normal (which add nothing).
  struct FeatureColumns {
    std::vector<float> dx, dy, nx, ny;
    std::size_t count = 0;  // the real ones
    float radius = 0;       // the largest offset's length
  };
  static constexpr std::size_t kScoreLanes = 8;
  // The columns of `features`, whose offsets are `dx` and `dy` (one per feature).
  static FeatureColumns Columns(const std::vector<float>& dx, const std::vector<float>& dy, const std::vector<Feature>& features);
  // The columns of EvenSubset's choice of at most `count` of the features `all` holds.
  static FeatureColumns EvenColumns(const FeatureColumns& all, std::size_t count);
  struct View {
    Eigen::Isometry3d camera_from_object;  // looking at the object centre, roll 0
    double distance_m = 0;
    float longitude_rad = 0, latitude_rad = 0;             // the pack's view parameters
    Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // object origin -> camera, object frame
    float log_eye_distance = 0;                            // log of that distance in metres
    std::vector<Feature> features;
    FeatureColumns columns;  // of features
    // An even subset of at most 320 of them for the position search: Sparse(); stored only for
    // views with more (otherwise the subset is all of them, `columns`).
    FeatureColumns sparse;
    const FeatureColumns& Sparse() const { return sparse.dx.empty() ? columns : sparse; }
    std::vector<int> children;  // on the next finer stored level
    float radius_px = 0;        // largest feature offset
    // The object centre the view looks at, object frame.
    Eigen::Vector3d centre_m() const { return camera_from_object.inverse() * Eigen::Vector3d(0, 0, distance_m); }
  };
  struct Level {
    int level = 0;
    float median_radius_px = 0;  // of the views' features
    std::size_t features = 0;    // of all views
    std::vector<View> views;
  };
  struct Model {
    std::string name, label;
    std::vector<Level> levels;  // finest first
    ViewIndex finest_views;     // of levels.front()'s views' directions and distances (NearestView)
  };
  std::vector<Model> models;
  CameraIntrinsics camera;
  double roll_min_rad = 0, roll_max_rad = 0;
  PoseRange pose_range;  // the pack's: the poses its views were rendered over (InPoseRange)
};

struct Match {
  int model = 0;                 // index into SearchModels::models
  int view = 0;                  // on the finest stored level
  double score = 0;
  double x = 0, y = 0;           // the object centre's projection, full-resolution pixels
  double rotation_rad = 0;       // in-plane, image x towards y
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();  // metres
  cv::Rect2d box;                // of the matched features, full-resolution pixels
};

// All matches of all models in one frame, strongest first per model. Deterministic for any
// thread count.
std::vector<Match> Search(const SearchModels& models, const std::vector<GradientLevel>& pyramid, const SearchOptions& options);

// The camera rotation that moves a view's object centre from the principal point to (x, y) and
// rolls it by r (camera `k` of the level the pixel is on).
Eigen::Matrix3d PlacementRotation(const CameraIntrinsics& k, double x, double y, double r);

// Of `n` elements, the index of the j-th of `keep` evenly spread over them (j < keep <= n).
inline std::size_t EvenSubsetIndex(std::size_t j, std::size_t n, std::size_t keep) { return j * n / keep; }

// At most `count` elements of `all`, evenly spread over it, in order.
template <class T>
std::vector<T> EvenSubset(const std::vector<T>& all, std::size_t count) {
  const std::size_t n = all.size(), keep = std::min(n, count);
  std::vector<T> out;
  out.reserve(keep);
  for (std::size_t i = 0; i < keep; ++i) out.push_back(all[EvenSubsetIndex(i, n, keep)]);
  return out;
}

// Intersection over union of two image boxes (the overlap that max_overlap bounds).
inline double BoxIoU(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

// Where a view's feature at offset (dx, dy) lands under a placement rotation (offsets times `scale`).
inline Eigen::Vector2d PlaceFeature(const CameraIntrinsics& k, const Eigen::Matrix3d& placement, float dx, float dy, double scale) {
  return k.Project(placement * Eigen::Vector3d(scale * dx / k.fx, scale * dy / k.fy, 1.0));
}

// Steger's score of a view's features placed with their centre at (x, y) and rotation r on one
// gradient level (camera `k`), with `scale` multiplying the feature offsets. Stops early by
// `greediness` once `min_score` is out of reach (tested after every eight features), returning
// the partial score. Runs eight features at a time with AVX2 where the processor has it, else
// the same sums one lane after the other (the same result to the bit either way).
double ScoreAt(const SearchModels::FeatureColumns& features, const GradientLevel& level, const CameraIntrinsics& k, double x, double y, double r,
               double scale, double min_score, double greediness);
// ScoreAt without AVX2 whatever the processor (for the test that the two agree).
double ScoreAtWithoutSimd(const SearchModels::FeatureColumns& features, const GradientLevel& level, const CameraIntrinsics& k, double x, double y,
                          double r, double scale, double min_score, double greediness);

// The top-level scan's sums: score[i] = the sum of runs[f][i] over the `count` features, for i in
// [begin, end); each response at most 25 (kResponseScale), and count at most 2,600 (16 bits).
// With `simd`, 32 positions at a time with AVX2 where the processor has it (the same sums).
void ScanSums(const unsigned char* const* runs, std::size_t count, std::size_t begin, std::size_t end, std::uint16_t* score, bool simd);

// The top-level scan's peaks in an image of scores (`cols` x `rows`, rows `stride` apart): each
// position of [x_lo, x_hi) x [y_lo, y_hi) scoring at least `threshold` that no neighbour inside
// the image beats (an equal one before it in raster order beats it), in raster order into *out.
// With `simd`, 16 positions at a time with AVX2 where the processor has it (the same peaks).
void ScanPeaks(const std::uint16_t* score, std::size_t stride, int cols, int rows, int x_lo, int x_hi, int y_lo, int y_hi, int threshold, bool simd,
               std::vector<std::pair<int, int>>* out);

// How many of the finest stored views of `models` lie inside the narrowing's distance, direction
// and longitude / latitude ranges (all of them when it narrows none).
std::size_t ViewsWithin(const SearchModels& models, const SearchOptions::PoseNarrowing& narrowing);

}  // namespace protofind
