// The matcher on frames rendered from known poses. The test links the offline libraries to make
// its data (a pack and rendered frames); the matcher itself links none of them.
#include "online/search/shape_search.h"

#include "online/refine/match_refinement.h"
#include "online/refine/pose_refinement.h"

#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <functional>

#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/files.h"
#include "common/random.h"
#include "formats/mesh_io.h"
#include "formats/pose_range_io.h"
#include "formats/view_pack.h"
#include "offline/database/kitchen.h"
#include "offline/scenes/scene_renderer.h"
#include "offline/views/build_views.h"
#include "offline/views/view_sampling.h"
#include "poisoned_level.h"
#include "soft_step.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

// A teapot (no symmetry) and its pack over a small pose range, built once.
struct Fixture {
  testing::TempDir dir;
  Mesh mesh;
  ViewPack pack;
  PoseRange range;
  Fixture() {
    Rng rng(21);
    mesh = kitchen::Build("teapot", rng, 3);
    WriteMesh(dir / "teapot.ply", mesh);
    mesh = LoadMesh(dir / "teapot.ply").mesh;  // as build-views sees it
    const nlohmann::json manifest = {{"format", "protofind-models"}, {"format_version", 1}, {"label", "teapot"},
                                     {"models", {{{"uid", "t"}, {"name", "teapot"}, {"file", "teapot.ply"}}}}};
    WriteFileAtomic(dir / "manifest.json", manifest.dump());
    range.longitude_min_rad = -0.6;
    range.longitude_max_rad = 0.6;
    range.latitude_min_rad = 0.3;
    range.latitude_max_rad = 0.7;
    range.roll_min_rad = -0.3;
    range.roll_max_rad = 0.3;
    range.distance_min_m = 0.45;
    range.distance_max_m = 0.6;
    range.camera = {500, 500, 319.5, 239.5, 640, 480};
    WritePoseRange(dir / "range.json", range);
    BuildViewsOptions o;
    o.models = dir / "manifest.json";
    o.pose_range = dir / "range.json";
    o.out = dir / "teapot.h5";
    o.levels = 4;
    o.finest_level = 2;
    o.max_views_per_level = 100000;
    BuildViews(o, "test");
    pack = ReadViewPack(o.out);
  }
  // The teapot at `camera_from_object` on a plain background: colour and depth.
  RenderedImages Render(const Eigen::Isometry3d& camera_from_object) const {
    SceneObject o;
    o.mesh = mesh;
    o.albedo = {0.8f, 0.8f, 0.8f};
    std::vector<SceneObject> objects = {o};
    return SceneRenderer(std::move(objects)).Render(camera_from_object, range.camera, {{Eigen::Vector3d(0.3, -0.5, 1), 0.8}});
  }
  // Its clean grey frame.
  cv::Mat Frame(const Eigen::Isometry3d& camera_from_object) const {
    const RenderedImages r = Render(camera_from_object);
    cv::Mat out;
    r.colour.convertTo(out, CV_8UC3, 255.0);
    return out;
  }
};

Fixture& Shared() {
  static Fixture f;
  return f;
}

TEST(ShapeSearch, FindsTheViewPixelAndRotationItWasRenderedFrom) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = f.pack.models[0].levels[0];
  ASSERT_EQ(finest.level, 2);
  int within_4_deg = 0;
  for (std::size_t v : {std::size_t(3), finest.views() / 2, finest.views() - 5}) {
    Eigen::Matrix4d t;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) t(r, c) = finest.camera_from_object[16 * v + std::size_t(4 * r + c)];
    Eigen::Isometry3d view;
    view.matrix() = t;
    // Rolled by 0.2 rad and moved so that the object centre lands at (250, 200).
    const double roll = 0.2;
    const Eigen::Vector3d n = Eigen::Vector3d((250 - 319.5) / 500.0, (200 - 239.5) / 500.0, 1).normalized();
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n).toRotationMatrix() *
                    Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Isometry3d truth = turn * view;
    const auto pyramid = BuildGradientPyramid(f.Frame(truth), {4, 10.f});
    SearchOptions o;
    o.min_score = 0.6;
    const auto matches = Search(models, pyramid, o);
    ASSERT_EQ(matches.size(), 1u) << "view " << v;
    const Match& m = matches[0];
    // Before the least-squares refinement (the next stage of the matcher): the 2D search alone
    // places the object within a few pixels and its distance within a distance shell.
    EXPECT_GT(m.score, 0.65) << "view " << v;
    EXPECT_NEAR(m.x, 250, 3.5) << "view " << v;
    EXPECT_NEAR(m.y, 200, 3.5) << "view " << v;
    EXPECT_NEAR(m.rotation_rad, roll, 0.05) << "view " << v;
    // The pose: rotation within a few degrees, unless another view fits at least as well as
    // the one rendered (the true view's score at the true placement, best of the pixel's
    // neighbours and a few rotation steps, on the finest stored level: views that far apart
    // can tie at a quarter of the resolution); position within 4% of the distance.
    const double angle = Eigen::AngleAxisd(m.camera_from_object.linear().transpose() * truth.linear()).angle() * 180 / M_PI;
    const CameraIntrinsics k2 = models.camera.AtLevel(2);
    double true_score = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        for (int step = -2; step <= 2; ++step)
          true_score = std::max(true_score, ScoreAt(models.models[0].levels[0].views[v].columns, pyramid[2], k2, (250 + 0.5) / 4 - 0.5 + dx,
                                                    (200 + 0.5) / 4 - 0.5 + dy, roll + step * 0.01, 1, 0, 0));
    if (angle >= 4.0) {
      EXPECT_GE(m.score, true_score - 0.01) << "view " << v << " matched view " << m.view << " at " << angle << " deg";
    } else {
      within_4_deg++;
    }
    EXPECT_LT((m.camera_from_object.translation() - truth.translation()).norm(), 0.04 * truth.translation().norm()) << "view " << v;
  }
  EXPECT_GE(within_4_deg, 2);
}

TEST(ShapeSearch, SameMatchesForAnyThreadCountAndNothingOnAnEmptyFrame) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = f.pack.models[0].levels[0];
  Eigen::Isometry3d view;
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t(r, c) = finest.camera_from_object[16 * 7 + std::size_t(4 * r + c)];
  view.matrix() = t;
  const auto pyramid = BuildGradientPyramid(f.Frame(view), {4, 10.f});
  SearchOptions o;
  o.num_matches = 0;
  o.min_score = 0.5;
  std::vector<Match> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = Search(models, pyramid, o);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = Search(models, pyramid, o);
  }
  ASSERT_EQ(one.size(), two.size());
  ASSERT_FALSE(one.empty());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].view, two[i].view);
    EXPECT_EQ(one[i].score, two[i].score);
    EXPECT_EQ(one[i].x, two[i].x);
  }
  const cv::Mat empty(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_TRUE(Search(models, BuildGradientPyramid(empty, {4, 10.f}), o).empty());
}

TEST(ShapeSearch, NarrowingKeepsTheMatchesInsideItsRegionAndViewRanges) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = f.pack.models[0].levels[0];
  const auto& views = models.models[0].levels.front().views;
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t(r, c) = finest.camera_from_object[16 * 7 + std::size_t(4 * r + c)];
  Eigen::Isometry3d view;
  view.matrix() = t;
  const auto pyramid = BuildGradientPyramid(f.Frame(view), {4, 10.f});
  SearchOptions o;  // every match, overlapping ones too: many views at the object's place
  o.num_matches = 0;
  o.min_score = 0.5;
  o.max_overlap = 1.0;
  const std::vector<Match> all = Search(models, pyramid, o);
  ASSERT_GT(all.size(), 10u);
  // Within the pack's whole pose range: nothing changes.
  SearchOptions whole = o;
  whole.narrow = SearchOptions::PoseNarrowing::Within(f.range);
  EXPECT_EQ(ViewsWithin(models, whole.narrow), views.size());
  const std::vector<Match> same = Search(models, pyramid, whole);
  ASSERT_EQ(same.size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(same[i].view, all[i].view);
  // Half of the longitudes; then all but a band round the rendered view's, given as a range
  // across the turn from +pi to -pi; then latitudes and distances.
  const double band = 0.2, rendered = views[7].longitude_rad;
  auto off_rendered = [&](double lon) { return std::abs(std::remainder(lon - rendered, 2 * M_PI)) >= band - 1e-5; };
  struct Case {
    const char* name;
    double lon_lo, lon_hi, lat_lo, lat_hi, d_lo, d_hi;
    std::function<bool(const SearchModels::View&)> inside;
  };
  const std::vector<Case> cases = {
      {"east half", 0.0, 0.6, -1.5, 1.5, 0, 0, [](const auto& v) { return v.longitude_rad >= -1e-5 && v.longitude_rad <= 0.6 + 1e-5; }},
      {"all but round the rendered view", rendered + band, rendered + 2 * M_PI - band, -1.5, 1.5, 0, 0,
       [&](const auto& v) { return off_rendered(v.longitude_rad); }},
      {"low latitudes", -M_PI, M_PI, 0.3, 0.45, 0, 0, [](const auto& v) { return v.latitude_rad <= 0.45 + 1e-5; }},
      {"near", -M_PI, M_PI, -1.5, 1.5, 0.45, 0.5, [](const auto& v) { return v.distance_m <= 0.5 + 1e-9; }},
  };
  for (const Case& c : cases) {
    SearchOptions n = o;
    n.narrow.box = true;
    n.narrow.longitude_min_rad = c.lon_lo;
    n.narrow.longitude_max_rad = c.lon_hi;
    n.narrow.latitude_min_rad = c.lat_lo;
    n.narrow.latitude_max_rad = c.lat_hi;
    n.narrow.distance_min_m = c.d_lo;
    n.narrow.distance_max_m = c.d_hi;
    const std::vector<Match> inside = Search(models, pyramid, n);
    EXPECT_FALSE(inside.empty()) << c.name;
    std::size_t within = 0;
    for (const auto& v : views) within += c.inside(v);
    EXPECT_EQ(ViewsWithin(models, n.narrow), within) << c.name;
    EXPECT_LT(within, views.size()) << c.name;
    for (const Match& m : inside) EXPECT_TRUE(c.inside(views[std::size_t(m.view)])) << c.name << ": view " << m.view;
    // The unnarrowed search found views outside (or the case tests nothing).
    bool outside = false;
    for (const Match& m : all) outside = outside || !c.inside(views[std::size_t(m.view)]);
    EXPECT_TRUE(outside) << c.name;
  }
  // A region: centres only inside it; round the object's place the best match stays.
  SearchOptions away = o;
  away.narrow.region = cv::Rect2d(0, 0, 120, 120);
  for (const Match& m : Search(models, pyramid, away)) EXPECT_TRUE(m.x <= 121 && m.y <= 121) << m.x << " " << m.y;
  SearchOptions round = o;
  round.narrow.region = cv::Rect2d(all[0].x - 30, all[0].y - 30, 60, 60);
  const std::vector<Match> there = Search(models, pyramid, round);
  ASSERT_FALSE(there.empty());
  EXPECT_EQ(there[0].view, all[0].view);
  EXPECT_EQ(there[0].x, all[0].x);
  SearchOptions wrong = o;
  wrong.narrow.box = true;
  wrong.narrow.latitude_min_rad = 0.5;
  wrong.narrow.latitude_max_rad = 0.4;
  try {
    Search(models, pyramid, wrong);
    ADD_FAILURE() << "a latitude range with min above max was searched";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUsage);
    EXPECT_NE(std::string(e.what()).find("latitude"), std::string::npos) << e.what();
  }
}

TEST(ShapeSearch, ScoreAtGivesTheSameScoresWithAndWithoutSimd) {
  // Every view of the finest stored level at placements around the object, off its edges and
  // partly outside the image, with and without early termination: the AVX2 path (where the
  // processor has it) and the plain one agree to the bit, and the score is a mean of |cos|.
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& level = models.models[0].levels[0];
  Eigen::Isometry3d view;
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t(r, c) = f.pack.models[0].levels[0].camera_from_object[16 * 3 + std::size_t(4 * r + c)];
  view.matrix() = t;
  const auto pyramid = BuildGradientPyramid(f.Frame(view), {4, 10.f});
  const CameraIntrinsics k = models.camera.AtLevel(level.level);
  const GradientLevel& g = pyramid[std::size_t(level.level)];
  Rng rng(5);
  int compared = 0, terminated = 0, high = 0;
  for (std::size_t v = 0; v < level.views.size(); v += 3) {
    const auto& columns = level.views[v].columns;
    ASSERT_EQ(columns.dx.size() % SearchModels::kScoreLanes, 0u);
    ASSERT_EQ(columns.count, level.views[v].features.size());
    for (int trial = 0; trial < 6; ++trial) {
      const double x = rng.Uniform(-20, g.direction.cols + 20), y = rng.Uniform(-20, g.direction.rows + 20);
      const double x_near = k.cx + rng.Uniform(-2, 2), y_near = k.cy + rng.Uniform(-2, 2);
      const double r = rng.Uniform(-0.3, 0.3);
      for (const auto& [px, py] : {std::pair{x, y}, std::pair{x_near, y_near}}) {
        for (const auto& [min_score, greediness] : {std::pair{0.0, 0.0}, std::pair{0.7, 0.8}, std::pair{0.9, 0.0}}) {
          const double a = ScoreAt(columns, g, k, px, py, r, 1.0, min_score, greediness);
          const double b = ScoreAtWithoutSimd(columns, g, k, px, py, r, 1.0, min_score, greediness);
          EXPECT_EQ(a, b) << "view " << v << " at " << px << ", " << py;
          EXPECT_GE(a, 0.0);
          EXPECT_LE(a, 1.0 + 1e-6);
          ++compared;
          if (min_score == 0.0) {
            high += a > 0.5;
          } else {
            terminated += a < ScoreAt(columns, g, k, px, py, r, 1.0, 0.0, 0.0);
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 300);
  EXPECT_GT(high, 0);        // some placements lie on the object
  EXPECT_GT(terminated, 0);  // and some stopped early
}

// The view `v` of the pack's finest level, turned so that the object centre lands at (x, y).
Eigen::Isometry3d ViewAt(const ViewPack& pack, std::size_t v, double x, double y, const CameraIntrinsics& k) {
  const auto& finest = pack.models[0].levels[0];
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t(r, c) = finest.camera_from_object[16 * v + std::size_t(4 * r + c)];
  Eigen::Isometry3d view;
  view.matrix() = t;
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = PlacementRotation(k, x, y, 0);
  return turn * view;
}

TEST(ShapeSearch, ATopLevelViewWithMoreFeaturesThanTheScansSumsHoldIsScannedWithASubset) {
  // The fixture's pack with every top-level view's features repeated until it has over 2,700
  // (more than a 16-bit sum of responses holds; the mean agreement, the score, is the same):
  // the teapot is still found where it was rendered (such views were left out of the scan, so
  // nothing was found).
  Fixture& f = Shared();
  ViewPack pack = f.pack;
  ViewPackLevel& top = pack.models[0].levels.back();
  std::vector<float> features;
  std::vector<std::uint64_t> offsets = {0};
  std::size_t fewest = 1u << 30;
  for (std::size_t v = 0; v < top.views(); ++v) {
    const std::size_t count = top.feature_offsets[v + 1] - top.feature_offsets[v];
    for (std::size_t copy = 0; copy < 2700 / std::max<std::size_t>(1, count) + 1; ++copy) {
      features.insert(features.end(), top.features.begin() + std::ptrdiff_t(6 * top.feature_offsets[v]),
                      top.features.begin() + std::ptrdiff_t(6 * top.feature_offsets[v + 1]));
    }
    offsets.push_back(features.size() / 6);
    if (count > 0) fewest = std::min<std::size_t>(fewest, offsets[v + 1] - offsets[v]);
  }
  top.features = std::move(features);
  top.feature_offsets = std::move(offsets);
  ASSERT_GT(fewest, 2700u);
  const SearchModels models(pack, "pack");
  const CameraIntrinsics& k = models.camera;
  const std::size_t v = f.pack.models[0].levels[0].views() / 2;
  const Eigen::Isometry3d truth = ViewAt(f.pack, v, 300, 220, k);
  const auto pyramid = BuildGradientPyramid(f.Frame(truth), {4, 10.f});
  SearchOptions o;
  o.min_score = 0.6;
  const auto matches = Search(models, pyramid, o);
  ASSERT_FALSE(matches.empty());
  EXPECT_NEAR(matches[0].x, 300, 4);
  EXPECT_NEAR(matches[0].y, 220, 4);
  EXPECT_GT(matches[0].score, 0.65);
}

// The scan's sums 32 positions at a time are the plain loop's and the definition's, for feature
// counts on and off the 8-bit groups' size and ranges on and off the 32 positions' steps.
TEST(ShapeSearch, ScanSumsThirtyTwoAtATimeAreThePlainLoopsAndTheDefinitions) {
  Rng rng(23);
  std::size_t checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t count = 1 + rng.Below(trial % 4 == 0 ? 2600 : 120), length = 1 + rng.Below(400);
    std::vector<std::vector<unsigned char>> responses(count, std::vector<unsigned char>(length));
    for (auto& r : responses)
      for (auto& v : r) v = static_cast<unsigned char>(rng.Below(26));
    std::vector<const unsigned char*> runs;
    for (const auto& r : responses) runs.push_back(r.data());
    const std::size_t begin = rng.Below(length), end = begin + rng.Below(length - begin + 1);
    std::vector<std::uint16_t> simd(length, 7), plain(length, 7);
    ScanSums(runs.data(), count, begin, end, simd.data(), true);
    ScanSums(runs.data(), count, begin, end, plain.data(), false);
    for (std::size_t i = 0; i < length; ++i) {
      std::uint32_t sum = 0;
      for (const auto& r : responses) sum += r[i];
      const std::uint16_t wanted = i >= begin && i < end ? std::uint16_t(sum) : 7;  // outside the range: untouched
      ASSERT_EQ(simd[i], wanted) << "trial " << trial << " at " << i;
      ASSERT_EQ(plain[i], wanted) << "trial " << trial << " at " << i;
    }
    checked += end - begin;
  }
  EXPECT_GT(checked, 2000u);
}

// The scan's peaks 16 at a time are the one-by-one test's, and both are the definition's: at
// least the threshold, above the neighbours before in raster order, at least those after (ties
// are common: scores are sums of a few small integers), the image's borders and a region inside it.
TEST(ShapeSearch, ScanPeaksSixteenAtATimeAreTheOneByOneTestsAndTheDefinitions) {
  Rng rng(17);
  std::size_t peaks = 0, interior = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int cols = 3 + int(rng.Below(70)), rows = 1 + int(rng.Below(30));
    const std::size_t stride = std::size_t(cols) + rng.Below(9);
    // Values past `cols` in a row are never read as neighbours: give them junk.
    std::vector<std::uint16_t> score(stride * std::size_t(rows));
    const int top = trial % 3 == 0 ? 65535 : 6;  // the full range (unsigned comparisons), or a few values, many of them equal
    for (auto& v : score) v = std::uint16_t(rng.Below(std::uint64_t(top) + 1));
    const int x_lo = trial % 2 ? int(rng.Below(std::uint64_t(cols))) : 0, y_lo = trial % 2 ? int(rng.Below(std::uint64_t(rows))) : 0;
    const int x_hi = trial % 2 ? x_lo + 1 + int(rng.Below(std::uint64_t(cols - x_lo))) : cols;
    const int y_hi = trial % 2 ? y_lo + 1 + int(rng.Below(std::uint64_t(rows - y_lo))) : rows;
    const int threshold = int(rng.Below(std::uint64_t(top) + 1));
    std::vector<std::pair<int, int>> simd, plain, wanted;
    ScanPeaks(score.data(), stride, cols, rows, x_lo, x_hi, y_lo, y_hi, threshold, true, &simd);
    ScanPeaks(score.data(), stride, cols, rows, x_lo, x_hi, y_lo, y_hi, threshold, false, &plain);
    auto at = [&](int x, int y) { return int(score[std::size_t(y) * stride + std::size_t(x)]); };
    for (int y = y_lo; y < y_hi; ++y)
      for (int x = x_lo; x < x_hi; ++x) {
        bool peak = at(x, y) >= threshold;
        for (int q = std::max(0, y - 1); q <= std::min(rows - 1, y + 1); ++q)
          for (int u = std::max(0, x - 1); u <= std::min(cols - 1, x + 1); ++u) {
            const bool before = q < y || (q == y && u < x), after = q > y || (q == y && u > x);
            if (before && at(u, q) >= at(x, y)) peak = false;
            if (after && at(u, q) > at(x, y)) peak = false;
          }
        if (peak) wanted.emplace_back(x, y);
      }
    EXPECT_EQ(simd, wanted) << "trial " << trial << ": " << cols << " x " << rows;
    EXPECT_EQ(plain, wanted) << "trial " << trial;
    peaks += wanted.size();
    for (const auto& [x, y] : wanted) interior += x > 0 && y > 0 && x + 1 < cols && y + 1 < rows;
  }
  EXPECT_GT(peaks, 100u);
  EXPECT_GT(interior, 50u);  // where the 16 at a time run
}

TEST(ShapeSearch, FurtherPlacesReachAPartlyHiddenObjectTheCandidateQuotaLeftOut) {
  // Two teapots: one whole, one partly beyond the right edge of the frame (its top-level
  // candidates all score below the whole one's many). With a quota of 4 candidates, all near one
  // place, only the whole one is found; with 4 further places, the other one too.
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const CameraIntrinsics& k = models.camera;
  const std::size_t v = f.pack.models[0].levels[0].views() / 2;
  const Eigen::Vector2d whole(200, 240), cut(610, 250);
  // The world is the whole one's object frame, lit as the fixture's frames are.
  const Eigen::Isometry3d camera_from_whole = ViewAt(f.pack, v, whole.x(), whole.y(), k);
  std::vector<SceneObject> objects(2);
  for (auto& o : objects) {
    o.mesh = f.mesh;
    o.albedo = {0.8f, 0.8f, 0.8f};
  }
  objects[1].world_from_object = camera_from_whole.inverse() * ViewAt(f.pack, v, cut.x(), cut.y(), k);
  const RenderedImages r = SceneRenderer(std::move(objects)).Render(camera_from_whole, f.range.camera, {{Eigen::Vector3d(0.3, -0.5, 1), 0.8}});
  cv::Mat frame;
  r.colour.convertTo(frame, CV_8UC3, 255.0);
  const auto pyramid = BuildGradientPyramid(frame, {4, 10.f});
  auto found_near = [&](const std::vector<Match>& matches, const Eigen::Vector2d& at) {
    for (const auto& m : matches)
      if (std::hypot(m.x - at.x(), m.y - at.y()) < 15) return true;  // the place (the refinement's to pin down)
    return false;
  };
  SearchOptions o;
  o.num_matches = 0;
  o.min_score = 0.3;
  o.candidates = 4;
  o.per_place = 4;
  o.more_places = 0;
  const auto quota_only = Search(models, pyramid, o);
  EXPECT_TRUE(found_near(quota_only, whole));
  EXPECT_FALSE(found_near(quota_only, cut));
  o.more_places = 4;
  const auto with_places = Search(models, pyramid, o);
  EXPECT_TRUE(found_near(with_places, whole));
  EXPECT_TRUE(found_near(with_places, cut));
}

double AngleDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

TEST(ShapeSearch, EveryViewAtAPlaceFindsViewsNearerAPartlyHiddenObjectsThanItsSamples) {
  // The teapot with a band of its image painted over (an occluder) at 13 poses, the tracking cut
  // down to the best sample of each of two places: the sample is often a view far from the one
  // rendered (at a quarter of the resolution, with a part hidden, many views fit about as well).
  // Every top-level view tried at the places brings the match nearer the rendered pose.
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const CameraIntrinsics& k = models.camera;
  const auto& finest = f.pack.models[0].levels[0];
  double off_deg = 0, on_deg = 0;
  int much_nearer = 0;
  for (std::size_t v = 0; v < finest.views(); v += finest.views() / 12) {
    const Eigen::Isometry3d truth = ViewAt(f.pack, v, 300, 230, k);
    cv::Mat frame = f.Frame(truth);
    cv::rectangle(frame, cv::Rect(300, 150, 70, 160), cv::Scalar(90, 110, 70), cv::FILLED);
    const auto pyramid = BuildGradientPyramid(frame, {4, 10.f});
    SearchOptions o;
    o.min_score = 0.3;
    o.candidates = 2;
    o.per_place = 1;
    o.more_places = 0;
    o.place_views = 0;
    const auto samples_only = Search(models, pyramid, o);
    o.place_views = 2;
    const auto every_view = Search(models, pyramid, o);
    ASSERT_FALSE(samples_only.empty()) << "view " << v;
    ASSERT_FALSE(every_view.empty()) << "view " << v;
    const double off = AngleDeg(samples_only[0].camera_from_object, truth), on = AngleDeg(every_view[0].camera_from_object, truth);
    off_deg += off;
    on_deg += on;
    much_nearer += on < off - 10;
  }
  EXPECT_LT(on_deg, 0.85 * off_deg);
  EXPECT_GE(much_nearer, 2);
}

// The angle between two poses' rotations, in degrees.
double AngleDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
}

// The nearest view's edge points refined from `start` (as a kept match's are, before its turns).
RefinedMatch RefinedFrom(const SearchModels& models, const GradientLevel& level, const CameraIntrinsics& k, const Eigen::Isometry3d& start) {
  RefinedMatch r;
  double roll = 0;
  r.view = NearestView(models, 0, start, &roll);
  r.points = ViewEdgePoints(models.models[0].levels.front().views[std::size_t(r.view)], roll);
  r.pose = RefinePose(r.points, level, k, start);
  return r;
}

// Mean distance, in pixels, between the projections of the view's points under two poses.
double Reprojection(const std::vector<EdgePoint>& points, const CameraIntrinsics& k, const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  double sum = 0;
  for (const auto& p : points) {
    const Eigen::Vector3d ca = a * p.point_m, cb = b * p.point_m;
    sum += std::hypot(k.fx * (ca.x() / ca.z() - cb.x() / cb.z()), k.fy * (ca.y() / ca.z() - cb.y() / cb.z()));
  }
  return sum / double(points.size());
}

// The refinement's projection of its edge points four at a time (AVX2, where the processor has
// it) is the one-point arithmetic, and both are Eigen's (as the refinement computed it before it
// had ProjectEdges) to the bit: camera point, pixel, edge normal and the residual's derivative;
// points behind the camera and edges seen end-on are marked, with a tail that is not a multiple of
// four and blocks that start inside the columns.
TEST(PoseRefinement, EdgeProjectionFourAtATimeIsTheOnePointArithmeticAndEigens) {
  Rng rng(23);
  const CameraIntrinsics k{612.5, 609.25, 318.7, 241.3};
  int compared = 0, marked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d axis = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
    pose.rotate(Eigen::AngleAxisd(rng.Uniform(-M_PI, M_PI), axis));
    pose.pretranslate(Eigen::Vector3d(rng.Uniform(-0.2, 0.2), rng.Uniform(-0.2, 0.2), rng.Uniform(0.3, 1.5)));
    EdgeColumns points;
    for (int i = 0; i < 300; ++i) {
      Eigen::Vector3d p(rng.Uniform(-0.15, 0.15), rng.Uniform(-0.15, 0.15), rng.Uniform(-0.15, 0.15));
      Eigen::Vector3d t(rng.Uniform(-1e-3, 1e-3), rng.Uniform(-1e-3, 1e-3), rng.Uniform(-1e-3, 1e-3));
      if (i % 37 == 5) p = pose.inverse() * Eigen::Vector3d(0.1, 0.0, -0.2);                            // behind the camera
      if (i % 41 == 7) t = pose.linear().transpose() * (pose * p).normalized() * 1e-3;                   // along the viewing ray
      points.Add(p, t);
    }
    const std::size_t begin = std::size_t(rng.Below(60)), count = std::min<std::size_t>(ProjectedEdges::kSize - rng.Below(7), points.size() - begin);
    ProjectedEdges simd, plain;
    ProjectEdges(k, pose, points, begin, count, &simd, true);
    ProjectEdges(k, pose, points, begin, count, &plain, false);
    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t i = begin + j;
      const Eigen::Vector3d p(points.x[i], points.y[i], points.z[i]), t(points.tx[i], points.ty[i], points.tz[i]);
      // The reference, in Eigen's expressions.
      const Eigen::Vector3d c = pose * p;
      const double z = c.z();
      Eigen::Matrix<double, 2, 3> du;
      du << k.fx / z, 0, -k.fx * c.x() / (z * z), 0, k.fy / z, -k.fy * c.y() / (z * z);
      const Eigen::Vector2d tangent = du * (pose.linear() * t);
      const bool ok = z > 1e-6 && tangent.norm() >= 1e-6;
      ASSERT_EQ(simd.ok[j], plain.ok[j]) << "point " << i;
      ASSERT_EQ(bool(plain.ok[j]), ok) << "point " << i;
      if (!ok) {
        ++marked;
        continue;
      }
      const Eigen::Vector2d u = k.Project(c), n = Eigen::Vector2d(-tangent.y(), tangent.x()) / tangent.norm();
      const Eigen::Vector3d a = du.transpose() * n;
      for (const ProjectedEdges* e : {&simd, &plain}) {
        EXPECT_EQ(e->cx[j], c.x());
        EXPECT_EQ(e->cy[j], c.y());
        EXPECT_EQ(e->cz[j], c.z());
        EXPECT_EQ(e->ux[j], u.x());
        EXPECT_EQ(e->uy[j], u.y());
        EXPECT_EQ(e->nx[j], n.x());
        EXPECT_EQ(e->ny[j], n.y());
        EXPECT_EQ(e->ax[j], a.x());
        EXPECT_EQ(e->ay[j], a.y());
        EXPECT_EQ(e->az[j], a.z()) << "point " << i;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 4000);
  EXPECT_GT(marked, 100);
}

TEST(PoseRefinement, ScoreCountsWeakGradientsInProportionDownToTheScoreContrast) {
  // A vertical step of 24 grey levels through x = 31.5 (its strongest pixels between 5 and 10),
  // and edge points along it: the score counts them, in proportion to the magnitude over 10, with
  // the score's contrast at 5, not at 10.
  const cv::Mat img = testing::SoftStep(0, 100, 124);
  CameraIntrinsics k;
  k.fx = k.fy = 100;
  k.cx = k.cy = 31.5;
  k.width = k.height = 64;
  std::vector<EdgePoint> points;
  for (int i = -20; i <= 20; ++i) points.push_back({Eigen::Vector3d(0, 0.01 * i, 1), 0.0});
  RefineOptions score_only;
  score_only.iterations = 0;
  const Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const GradientLevel level = BuildGradientPyramid(img, {1, 10.f, 5.f})[0];
  const double magnitude = level.magnitude.at<float>(32, 32);  // the pixel the points fall on (x 31.5 rounds to 32)
  ASSERT_GT(magnitude, 5.0);
  ASSERT_LT(magnitude, 10.0);
  const double counted = RefinePose(points, level, k, pose, score_only).score;
  const double not_counted = RefinePose(points, BuildGradientPyramid(img, {1, 10.f, 10.f})[0], k, pose, score_only).score;
  EXPECT_NEAR(counted, magnitude / 10, 0.01);
  EXPECT_EQ(not_counted, 0.0);
}

TEST(PoseRefinement, PlaceScoreCountsPointsThatAgreeToAFewDegrees) {
  // A strong vertical step through x = 31.5 and edge points on it whose normals are turned 0, 10
  // and 20 degrees off its gradient: the score counts |cos|, the place score |cos|^16. On a weak
  // step (its gradient under --min-contrast) both count in proportion to the magnitude.
  CameraIntrinsics k;
  k.fx = k.fy = 100;
  k.cx = k.cy = 31.5;
  k.width = k.height = 64;
  auto step = [](uchar height) { return BuildGradientPyramid(testing::SoftStep(0, 100, uchar(100 + height)), {1, 10.f, 5.f})[0]; };
  auto points = [](double off_deg) {
    std::vector<EdgePoint> out;
    for (int i = -20; i <= 20; ++i) out.push_back({Eigen::Vector3d(0, 0.01 * i, 1), off_deg * M_PI / 180});
    return out;
  };
  RefineOptions score_only;
  score_only.iterations = 0;
  const Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const GradientLevel strong = step(80);
  ASSERT_GT(strong.magnitude.at<float>(32, 32), 10.f);
  for (double off : {0.0, 10.0, 20.0}) {
    const RefinedPose r = RefinePose(points(off), strong, k, pose, score_only);
    const double c = std::cos(off * M_PI / 180);
    EXPECT_NEAR(r.score, c, 1e-4) << off << " degrees off";
    EXPECT_NEAR(r.place_score, std::pow(c, kPlaceScorePower), 1e-3) << off << " degrees off";
  }
  EXPECT_LT(RefinePose(points(20), strong, k, pose, score_only).place_score, 0.4);
  const GradientLevel weak = step(24);
  const double w = weak.magnitude.at<float>(32, 32) / 10;
  ASSERT_GT(w, 0.5);
  ASSERT_LT(w, 1.0);
  const RefinedPose aligned = RefinePose(points(0), weak, k, pose, score_only), off = RefinePose(points(10), weak, k, pose, score_only);
  EXPECT_NEAR(aligned.place_score, w, 0.01);
  EXPECT_NEAR(aligned.place_score, aligned.score, 1e-6);
  EXPECT_NEAR(off.place_score, w * std::pow(std::cos(10 * M_PI / 180), kPlaceScorePower), 0.01);
}

TEST(MatchRefinement, AModelFittedToTextureScoresLikeADetectionButIsNotReported) {
  // On a texture of edges in every direction, the teapot's edge points refined from where it
  // would be find an edge of about their direction nearly everywhere: Steger's mean |cos| gives
  // that pose the score of a detection. Few of them agree to a few degrees, so its place score
  // stays low and the pose is not reported (Reported); the teapot itself, rendered there, is.
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  cv::Mat texture(f.range.camera.height, f.range.camera.width, CV_8UC3);
  cv::RNG rng(5);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(texture, texture, {0, 0}, 1.0);
  const GradientLevel on_texture = BuildGradientPyramid(texture, {1, 10.f})[0];
  for (std::size_t v : {std::size_t(5), finest.views.size() / 2, finest.views.size() - 3}) {
    const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
    const std::vector<EdgePoint> points = ViewEdgePoints(finest.views[v], 0);
    const RefinedPose object = RefinePose(points, BuildGradientPyramid(f.Frame(truth), {1, 10.f})[0], f.range.camera, truth);
    const RefinedPose clutter = RefinePose(points, on_texture, f.range.camera, truth);
    EXPECT_TRUE(Reported(object)) << "view " << v << ": score " << object.score << ", place score " << object.place_score;
    // (0.62-0.67 against the object's 0.75-0.85; place scores 0.20-0.22 against 0.56-0.63)
    EXPECT_GE(clutter.score, kDefaultMinRefinedScore) << "view " << v;
    EXPECT_LT(clutter.place_score, kDefaultMinPlaceScore) << "view " << v << ": place score " << clutter.place_score;
    EXPECT_FALSE(Reported(clutter)) << "view " << v;
  }
}

TEST(PoseRefinement, PullsPerturbedPosesOntoTheImageEdges) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  for (std::size_t v : {std::size_t(11), finest.views.size() / 3, finest.views.size() - 9}) {
    const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
    const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
    // The view's own edge points, as the search hands them over.
    std::vector<EdgePoint> points;
    for (const auto& p : finest.views[v].features) points.push_back({p.point_m.cast<double>(), double(p.angle)});
    for (int trial = 0; trial < 3; ++trial) {
      Rng rng(100 + v + std::size_t(trial));
      const Eigen::Vector3d axis = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
      Eigen::Isometry3d start = truth;
      // About as far off as the pyramid search leaves a match: a few pixels.
      start.prerotate(Eigen::AngleAxisd(0.4 * M_PI / 180, axis));
      start.pretranslate(Eigen::Vector3d(rng.Uniform(-1.5e-3, 1.5e-3), rng.Uniform(-1.5e-3, 1.5e-3), rng.Uniform(-3e-3, 3e-3)));
      const RefinedPose r = RefinePose(points, pyramid[0], f.range.camera, start);
      // Its sums run in blocks of points in parallel: the same pose to the bit on one thread.
      if (trial == 0) {
        ASSERT_GT(points.size(), 128u) << "the view should have points for more than one block";
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        const RefinedPose serial = RefinePose(points, pyramid[0], f.range.camera, start);
        EXPECT_TRUE(serial.camera_from_object.matrix() == r.camera_from_object.matrix()) << "view " << v;
        EXPECT_EQ(serial.score, r.score);
      }
      // What edges alone pin down: where the model's edges fall in the image. (Out-of-plane
      // rotation and distance are weakly held by a single view's edges; see the issue notes.)
      const double before = Reprojection(points, f.range.camera, start, truth);
      const double after = Reprojection(points, f.range.camera, r.camera_from_object, truth);
      EXPECT_LT(after, 0.5 * before) << "view " << v << " trial " << trial << ": " << before << " -> " << after << " px";
      EXPECT_LT(after, 2.0) << "view " << v << " trial " << trial;
      EXPECT_GT(r.inliers, 20);
      EXPECT_TRUE(r.covariance.allFinite());
    }
  }
}

}  // namespace
}  // namespace protofind

namespace protofind {
namespace {

// The polish RefineKeptMatch gives the reported pose: edges placed by interpolation and Tukey's c
// narrowing, on a frame with striped clutter round the object (which pulls a wide c outwards).
TEST(PoseRefinement, PolishPlacesTheEdgesWithinATenthOfAPixel) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const RefineOptions polish = PolishOptions();
  double sum_plain = 0, sum_polished = 0;
  int n = 0;
  for (std::size_t v : {std::size_t(5), finest.views.size() / 2, finest.views.size() - 4}) {
    const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
    cv::Mat frame = f.Frame(truth);
    // Stripes of 7 px on the black background.
    for (int y = 0; y < frame.rows; ++y) {
      for (int x = 0; x < frame.cols; ++x) {
        auto& c = frame.at<cv::Vec3b>(y, x);
        if (c == cv::Vec3b(0, 0, 0)) c = cv::Vec3b::all(uchar(((x + 2 * y) / 7) % 2 ? 90 : 30));
      }
    }
    cv::GaussianBlur(frame, frame, cv::Size(0, 0), 0.7);
    const auto pyramid = BuildGradientPyramid(frame, {1, 10.f});
    std::vector<EdgePoint> points;
    for (const auto& p : finest.views[v].features) points.push_back({p.point_m.cast<double>(), double(p.angle)});
    for (int trial = 0; trial < 3; ++trial) {
      Rng rng(300 + v + std::size_t(trial));
      Eigen::Isometry3d start = truth;
      start.pretranslate(Eigen::Vector3d(rng.Uniform(-1e-3, 1e-3), rng.Uniform(-1e-3, 1e-3), rng.Uniform(-3e-3, 3e-3)));
      const RefinedPose plain = RefinePose(points, pyramid[0], f.range.camera, start);
      const RefinedPose polished = RefinePose(points, pyramid[0], f.range.camera, plain.camera_from_object, polish);
      const double e_plain = Reprojection(points, f.range.camera, plain.camera_from_object, truth);
      const double e_polished = Reprojection(points, f.range.camera, polished.camera_from_object, truth);
      sum_plain += e_plain;
      sum_polished += e_polished;
      ++n;
    }
  }
  // Measured: 0.135 px on average without the polish, 0.065 with it.
  EXPECT_LT(sum_polished / n, 0.1);
  EXPECT_LT(sum_polished, 0.7 * sum_plain);
}

// A square 0.1 m across, 1 m in front of the camera (50 px across), between two edges of the
// image on every side: 2.3 px outside it and 1.6 px inside (a bright band between them). Every
// edge point has a compatible edge 2 whole pixels away on both sides. The polish takes the nearer
// sub-pixel place on every side, so the square shrinks onto the inner edges and stays centred;
// taking the normal's negative side, which lies outside on two of the square's sides and inside on
// the other two (the normals all point into the image's upper half), moves it sideways.
TEST(PoseRefinement, PolishDecidesEdgesOnBothSidesByTheirSubPixelPlaces) {
  const CameraIntrinsics k{500, 500, 100, 100, 200, 200};
  const double half = 0.05;
  std::vector<EdgePoint> points;
  for (int i = 0; i < 40; ++i) {
    const double s = -half + (i + 0.5) * 2 * half / 40;
    points.push_back({Eigen::Vector3d(-half, s, 0), 0.0});
    points.push_back({Eigen::Vector3d(half, s, 0), 0.0});
    points.push_back({Eigen::Vector3d(s, -half, 0), M_PI / 2});
    points.push_back({Eigen::Vector3d(s, half, 0), M_PI / 2});
  }
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.translation() = Eigen::Vector3d(0, 0, 1);
  // The square's sides project 25 px from the centre, on pixel centres; drawn 8 times finer, then
  // averaged down.
  const int f = 8;
  cv::Mat fine(200 * f, 200 * f, CV_8UC1, cv::Scalar(60));
  auto square = [&](double r_px, int value) {
    const double lo = (100 - r_px + 0.5) * f, hi = (100 + r_px + 0.5) * f;
    cv::rectangle(fine, cv::Point(int(std::lround(lo)), int(std::lround(lo))), cv::Point(int(std::lround(hi)) - 1, int(std::lround(hi)) - 1), cv::Scalar(value), cv::FILLED);
  };
  square(25 + 2.3, 200);
  square(25 - 1.6, 120);
  cv::Mat image;
  cv::resize(fine, image, cv::Size(200, 200), 0, 0, cv::INTER_AREA);
  const auto pyramid = BuildGradientPyramid(image, {1, 10.f});
  const RefinedPose polished = RefinePose(points, pyramid[0], k, truth, PolishOptions());
  const Eigen::Vector3d t = polished.camera_from_object.translation();
  const Eigen::Vector2d centre = k.Project(t);
  EXPECT_NEAR(centre.x(), 100, 0.2);
  EXPECT_NEAR(centre.y(), 100, 0.2);
  // Shrunk onto the inner edges: 25 px -> 23.4, the distance 25 / 23.4 times as far.
  EXPECT_NEAR(t.z(), 25 / 23.4, 0.02);
}

TEST(MatchRefinement, TurnsAboutTheUpAxisFindTheTurnALocalRefinementMisses) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  // 20 and 80 degrees: one round of turns; 140: beyond the largest turn (96), so rounds from
  // where the first one leads.
  for (const double deg : {20.0, 80.0, 140.0})
    for (std::size_t v : {finest.views.size() / 4, finest.views.size() / 2}) {
      const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
      const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
      // The teapot turned about its up axis, through the centre the views look at.
      const Eigen::Vector3d centre = truth.inverse() * Eigen::Vector3d(0, 0, finest.views[v].distance_m);
      const Eigen::Isometry3d start = TurnedPose(truth, centre, {ObjectTurn::Kind::kUp, deg * M_PI / 180});
      RefinedMatch r = RefinedFrom(models, pyramid[0], f.range.camera, start);
      const double local = AngleDeg(r.pose.camera_from_object, truth);
      EXPECT_GT(local, 8.0) << "view " << v << ", " << deg << " deg: the local refinement alone should stay far off";
      if (deg > 96) {
        RefinedMatch one_round = r;
        RefineTurns(models, 0, pyramid[0], f.range.camera, &one_round, KeptMatchTurns(), {}, 1);
        EXPECT_GT(AngleDeg(one_round.pose.camera_from_object, truth), 8.0) << "view " << v << ": one round cannot turn " << deg << " deg";
      }
      RefineTurns(models, 0, pyramid[0], f.range.camera, &r, KeptMatchTurns());
      const double turned = AngleDeg(r.pose.camera_from_object, truth);
      EXPECT_LT(turned, 4.0) << "view " << v << ", " << deg << " deg: " << local << " -> " << turned << " deg";
    }
}

// On a lazily made full-resolution level (GradientPyramidOptions::lazy_finest), what the search
// and the refinement read is made where they read it: the same scores, and the same kept pose
// after the nearest views, turns and polish, to the bit, as on the level made in full, with a
// part of the level made. Placements all over the image and partly off it too.
TEST(MatchRefinement, OnALazilyMadeFinestLevelTheSameAsOnTheFullOne) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const CameraIntrinsics& k = f.range.camera;
  Rng rng(8);
  for (std::size_t v : {finest.views.size() / 4, finest.views.size() / 2}) {
    const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
    const cv::Mat frame = f.Frame(truth);
    GradientPyramidOptions o;
    o.levels = 1;
    const auto full = BuildGradientPyramid(frame, o);
    // The finest stored level's views (level 2) scaled onto level 0, each on a level of its own:
    // every pixel a feature lands on is made, and the score is the full level's.
    const double scale = std::ldexp(1.0, finest.level);
    int compared = 0, unmade = 0;
    for (std::size_t w = 0; w < finest.views.size(); w += 25) {
      const double x = w % 2 ? rng.Uniform(-40, 680) : k.cx + rng.Uniform(-8, 8), y = w % 2 ? rng.Uniform(-40, 520) : k.cy + rng.Uniform(-8, 8);
      const double r = rng.Uniform(-0.3, 0.3);
      const auto& columns = finest.views[w].columns;
      const auto one = testing::PoisonedLazyPyramid(frame, o);
      EXPECT_EQ(ScoreAt(columns, one[0], k, x, y, r, scale, 0, 0), ScoreAt(columns, full[0], k, x, y, r, scale, 0, 0)) << "view " << w << " at " << x << ", " << y;
      Eigen::Matrix3d h;
      h << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
      h = h * PlacementRotation(k, x, y, r) * Eigen::Vector3d(scale / k.fx, scale / k.fy, 1.0).asDiagonal();
      for (std::size_t i = 0; i < columns.count; ++i) {
        const Eigen::Vector3d u = h * Eigen::Vector3d(columns.dx[i], columns.dy[i], 1);
        const int px = int(std::lround(u.x() / u.z())), py = int(std::lround(u.y() / u.z()));
        if (px >= 0 && py >= 0 && px < 640 && py < 480) unmade += !one[0].Made(px, py);
      }
      EXPECT_LT(one[0].MadeShare(), 0.5);
      ++compared;
    }
    EXPECT_GT(compared, 40);
    EXPECT_EQ(unmade, 0);
    const Eigen::Vector3d centre = truth.inverse() * Eigen::Vector3d(0, 0, finest.views[v].distance_m);
    const Eigen::Isometry3d start = TurnedPose(truth, centre, {ObjectTurn::Kind::kUp, 20 * M_PI / 180});
    const auto fresh = testing::PoisonedLazyPyramid(frame, o);
    RefinedMatch a = RefinedFrom(models, full[0], k, start), b = RefinedFrom(models, fresh[0], k, start);
    RefineKeptMatch(models, 0, full[0], k, &a, true);
    RefineKeptMatch(models, 0, fresh[0], k, &b, true);
    EXPECT_TRUE(a.pose.camera_from_object.matrix() == b.pose.camera_from_object.matrix()) << "view " << v;
    EXPECT_EQ(a.pose.score, b.pose.score);
    EXPECT_EQ(a.pose.place_score, b.pose.place_score);
    EXPECT_EQ(a.view, b.view);
    EXPECT_LT(AngleDeg(b.pose.camera_from_object, truth), 2.0) << "view " << v;
    EXPECT_LT(fresh[0].MadeShare(), 0.7) << "view " << v;
    // The polish's edge search, the last to read, reaches 3 px along the normals and a pixel
    // beyond for its interpolation: all of that is made.
    int unmade_read = 0;
    for (const EdgePoint& p : b.points) {
      const Eigen::Vector2d u = k.Project(b.pose.camera_from_object * p.point_m);
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx) {
          const int px = int(std::floor(u.x())) + dx, py = int(std::floor(u.y())) + dy;
          if (px >= 0 && py >= 0 && px < 640 && py < 480) unmade_read += !fresh[0].Made(px, py);
        }
    }
    EXPECT_EQ(unmade_read, 0) << "view " << v;
  }
}

// The turns' sideways reach follows the object's size in the image: a fifth of its radius (the
// farthest edge point of the view from the centre, measured here on the projected points) in
// steps of 4 px, from 12 to 24.
TEST(MatchRefinement, TurnsReachSidewaysByTheObjectsSizeInTheImage) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const CameraIntrinsics& k = f.range.camera;
  for (std::size_t v : {std::size_t(0), finest.views.size() / 3, 2 * finest.views.size() / 3}) {
    const auto& view = finest.views[v];
    const Eigen::Vector3d centre = view.centre_m();
    int last = 1 << 30;
    for (const double scale : {0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 4.0}) {  // the distance, times the view's
      RefinedMatch r;
      r.view = int(v);
      r.pose.camera_from_object = view.camera_from_object;
      r.pose.camera_from_object.pretranslate((scale - 1) * (view.camera_from_object * centre));
      const int reach = TurnReachPx(models, 0, r);
      double radius_px = 0;
      const Eigen::Vector2d c = k.Project(r.pose.camera_from_object * centre);
      for (const auto& p : ViewEdgePoints(view, 0)) radius_px = std::max(radius_px, (k.Project(r.pose.camera_from_object * p.point_m) - c).norm());
      EXPECT_EQ(reach % 4, 0) << "view " << v << " at " << scale;
      EXPECT_GE(reach, 12);
      EXPECT_LE(reach, 24);
      EXPECT_LE(reach, last) << "view " << v << ": nearer is never less";
      last = reach;
      if (0.22 * radius_px > 14 && 0.22 * radius_px < 22) {
        EXPECT_NEAR(reach, 0.22 * radius_px, 2.5) << "view " << v << " at " << scale;
      }
      if (0.22 * radius_px < 10) {
        EXPECT_EQ(reach, 12) << "view " << v << " at " << scale;
      }
      if (0.22 * radius_px > 26) {
        EXPECT_EQ(reach, 24) << "view " << v << " at " << scale;
      }
    }
  }
}

TEST(MatchRefinement, SettlingTheUpAngleFindsTheTruthBetweenTheTurnsSteps) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  // Turned by 3 to 11 degrees (between the turns' 8-degree steps) about the up axis through the
  // centre the views look at.
  int stayed_off = 0;
  for (const double deg : {-11.0, -5.0, 3.0, 7.0, 10.0})
    for (std::size_t v : {finest.views.size() / 4, finest.views.size() / 2}) {
      const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
      const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
      const Eigen::Vector3d centre = truth.inverse() * Eigen::Vector3d(0, 0, finest.views[v].distance_m);
      RefinedMatch r = RefinedFrom(models, pyramid[0], f.range.camera, TurnedPose(truth, centre, {ObjectTurn::Kind::kUp, deg * M_PI / 180}));
      const double local = AngleDeg(r.pose.camera_from_object, truth);
      stayed_off += local > 2.0;
      const double score = r.pose.score;
      SettleUpAngle(models, 0, pyramid[0], f.range.camera, &r);
      const double settled = AngleDeg(r.pose.camera_from_object, truth);
      EXPECT_LT(settled, 1.0) << "view " << v << ", " << deg << " deg: " << local << " -> " << settled << " deg";
      EXPECT_GE(r.pose.score, score) << "view " << v << ", " << deg << " deg";
    }
  // The local refinement alone leaves most of them off (else this tests nothing).
  EXPECT_GE(stayed_off, 5);
}

TEST(MatchRefinement, TiltsAndDistanceStepsFindWhatALocalRefinementMisses) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  // Tilted by 14 degrees towards or away from the camera, or 18% nearer or further.
  struct Move {
    bool tilt;
    double amount;
  };
  for (const Move move : {Move{true, -14.0}, Move{true, 14.0}, Move{false, -0.18}, Move{false, 0.18}})
    for (std::size_t v : {finest.views.size() / 3, 2 * finest.views.size() / 3}) {
      const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
      const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
      const Eigen::Vector3d centre = truth.inverse() * Eigen::Vector3d(0, 0, finest.views[v].distance_m);
      const Eigen::Isometry3d start = move.tilt ? TurnedPose(truth, centre, {ObjectTurn::Kind::kTilt, move.amount * M_PI / 180})
                                                : TurnedPose(truth, centre, {ObjectTurn::Kind::kDistance, move.amount});
      RefinedMatch r = RefinedFrom(models, pyramid[0], f.range.camera, start);
      auto off = [&](const Eigen::Isometry3d& p) {
        return move.tilt ? AngleDeg(p, truth) : 100 * std::abs((p * centre).norm() / (truth * centre).norm() - 1);
      };
      const double local = off(r.pose.camera_from_object);
      RefineTurns(models, 0, pyramid[0], f.range.camera, &r, KeptMatchTurns());
      const double moved = off(r.pose.camera_from_object);
      const char* unit = move.tilt ? " deg" : "% of the distance";
      EXPECT_GT(local, move.tilt ? 6.0 : 3.0) << "view " << v << ", " << move.amount << ": the local refinement alone should stay far off";
      EXPECT_LT(moved, move.tilt ? 3.0 : 1.0) << "view " << v << ", " << move.amount << ": " << local << " -> " << moved << unit;
    }
}

// With a depth map: the pose the local refinement leaves turned round, its spout and handle
// where the depth sees the wall behind them, is turned until the depth agrees: the truth; the true
// pose stays as it is, at the teapot's size or a larger one's; and where the depth sees only the
// wall, no pose of the teapot agrees.
TEST(MatchRefinement, DepthTurnsAPoseItSeesThroughToOneItAgreesWithOrRefutesIt) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const CameraIntrinsics& k = f.range.camera;
  for (std::size_t v : {finest.views.size() / 4, finest.views.size() / 2}) {
    const Eigen::Isometry3d truth = finest.views[v].camera_from_object;
    const RenderedImages images = f.Render(truth);
    cv::Mat grey;
    images.colour.convertTo(grey, CV_8UC3, 255.0);
    const auto pyramid = BuildGradientPyramid(grey, {1, 10.f});
    // A wall 0.25 m behind the teapot where the renderer met nothing.
    const float wall_m = float(finest.views[v].distance_m + 0.25);
    cv::Mat depth = images.depth.clone();
    depth.setTo(wall_m, images.depth == 0);
    const DepthFrame seen = MakeDepthFrame(depth);
    const RefinedMatch at_truth = RefinedFrom(models, pyramid[0], k, truth);
    ASSERT_LT(AngleDeg(at_truth.pose.camera_from_object, truth), 1.0);
    EXPECT_EQ(CheckFreeSpace(at_truth.points, at_truth.pose.camera_from_object, k, seen).seen_through, 0) << "view " << v;
    for (const double size : {1.0, 1.3}) {  // the real teapot 1.3 times the model: seen 1.3 times as far
      RefinedMatch r = at_truth;
      ASSERT_TRUE(ReconcileWithDepth(models, 0, pyramid[0], k, size == 1 ? seen : MakeDepthFrame(depth * size), &r)) << "view " << v << ", size " << size;
      EXPECT_TRUE(r.pose.camera_from_object.isApprox(at_truth.pose.camera_from_object)) << "view " << v << ", size " << size << ": the pose should stay";
    }
    const Eigen::Vector3d centre = truth.inverse() * Eigen::Vector3d(0, 0, finest.views[v].distance_m);
    RefinedMatch r = RefinedFrom(models, pyramid[0], k, TurnedPose(truth, centre, {ObjectTurn::Kind::kUp, 140 * M_PI / 180}));
    const double local = AngleDeg(r.pose.camera_from_object, truth);
    ASSERT_GT(local, 8.0) << "view " << v << ": the local refinement alone should stay far off";
    EXPECT_GT(CheckFreeSpace(r.points, r.pose.camera_from_object, k, seen).share(), kSeenThroughShare) << "view " << v;
    ASSERT_TRUE(ReconcileWithDepth(models, 0, pyramid[0], k, seen, &r)) << "view " << v;
    EXPECT_LT(AngleDeg(r.pose.camera_from_object, truth), 4.0) << "view " << v << ": " << local << " deg off";
    RefinedMatch nothing_there = at_truth;
    EXPECT_FALSE(ReconcileWithDepth(models, 0, pyramid[0], k, MakeDepthFrame(cv::Mat(depth.size(), CV_32F, cv::Scalar(wall_m))), &nothing_there))
        << "view " << v;
  }
}

TEST(MatchRefinement, KeptRivalsAreTheMatchesAtItsPlaceWithinTheMargin) {
  std::vector<Match> matches;
  std::vector<double> scores;
  auto add = [&](int model, double x, double score) {
    Match m;
    m.model = model;
    m.box = cv::Rect2d(x, 100, 50, 50);
    matches.push_back(m);
    scores.push_back(score);
  };
  add(0, 100, 0.60);  // 0: the kept one
  add(0, 105, 0.55);  // 1: a rival
  add(0, 100, 0.60 - kRivalMargin - 0.01);  // 2: too far behind
  add(1, 100, 0.58);  // 3: another model
  add(0, 300, 0.60 - kOtherPlaceMargin - 0.01);  // 4: another place, too far behind for one
  add(0, 98, 0.62);   // 5: a rival that ranks above the kept one
  add(0, 400, 0.60 - kOtherPlaceMargin + 0.01);  // 6: another place, close enough
  for (int i = 0; i < 10; ++i) add(0, 102, 0.50);  // 7-16: rivals, more than the cap holds
  const std::vector<std::size_t> rivals = KeptRivals(matches, scores, 0, 0.5);
  ASSERT_EQ(rivals.size(), kKeptRivals);
  EXPECT_EQ(rivals[0], 0u);  // the kept one first
  EXPECT_EQ(rivals[1], 5u);
  EXPECT_EQ(rivals[2], 6u);
  EXPECT_EQ(rivals[3], 1u);
  for (std::size_t j = 4; j < rivals.size(); ++j) EXPECT_EQ(rivals[j], j + 3) << "then the equal ones in order";
  // Not at the place of another detection kept.
  const std::vector<std::size_t> beside_six = KeptRivals(matches, scores, 0, 0.5, {6});
  ASSERT_EQ(beside_six.size(), kKeptRivals);
  EXPECT_EQ(beside_six[2], 1u);
  EXPECT_EQ(std::count(beside_six.begin(), beside_six.end(), 6u), 0);
  // Elsewhere, a match ahead is a rival and one further behind than kOtherPlaceMargin is not.
  const std::vector<Match> two = {matches[0], matches[4]};
  const std::vector<double> two_scores = {scores[0], scores[4]};
  EXPECT_EQ(KeptRivals(two, two_scores, 0, 0.5), std::vector<std::size_t>{0});
  EXPECT_EQ(KeptRivals(two, two_scores, 1, 0.5), (std::vector<std::size_t>{1, 0}));
}

TEST(MatchRefinement, OfTwoPosesApartThatScoreAlikeTheOneAgreeingWithMoreOfTheImageWins) {
  auto pose = [](double turn_deg, double score, std::size_t points) {
    RefinedMatch r;
    r.pose.camera_from_object = Eigen::Isometry3d(Eigen::AngleAxisd(turn_deg * M_PI / 180, Eigen::Vector3d::UnitY()));
    r.pose.score = score;
    r.points.resize(points);
    return r;
  };
  const RefinedMatch current = pose(0, 0.75, 200);  // a mug's handle turned out of sight: fewer points
  // Turned far, a little under the current score but with many more points agreeing: it wins.
  EXPECT_TRUE(TurnReplaces(pose(40, 0.73, 300), current));
  // Far and a little over, but with fewer points agreeing in all: it loses.
  EXPECT_FALSE(TurnReplaces(pose(40, 0.76, 150), current));
  // Beyond kTieScore the score decides.
  EXPECT_FALSE(TurnReplaces(pose(40, 0.75 - kTieScore - 0.01, 1000), current));
  EXPECT_TRUE(TurnReplaces(pose(40, 0.75 + kTieScore + 0.01, 100), current));
  // Nearer than kTieApartRad (the same pose seen from a neighbouring view) the score decides too.
  const double near_deg = 0.5 * kTieApartRad * 180 / M_PI;
  EXPECT_FALSE(TurnReplaces(pose(near_deg, 0.73, 300), current));
  EXPECT_TRUE(TurnReplaces(pose(near_deg, 0.76, 150), current));
  EXPECT_FALSE(TurnReplaces(pose(near_deg, 0.75, 200), current)) << "a tie does not replace";
}

TEST(MatchRefinement, DetectionsArePlacesByPlaceScoreAndTheBestScoringMatchAtEach) {
  std::vector<Match> matches;
  std::vector<RefinedPose> poses;
  auto add = [&](int model, double x, double score, double place_score) {
    Match m;
    m.model = model;
    m.box = cv::Rect2d(x, 100, 50, 50);
    matches.push_back(m);
    RefinedPose p;
    p.score = score;
    p.place_score = place_score;
    poses.push_back(p);
  };
  add(0, 100, 0.72, 0.40);  // 0: clutter: the best score, a low place score
  add(0, 300, 0.66, 0.52);  // 1: the object, partly hidden
  add(0, 303, 0.70, 0.48);  // 2: the object seen from a better view (or turn): it reports the place
  add(0, 296, 0.60, 0.50);  // 3: and a worse one
  add(1, 100, 0.50, 0.45);  // 4: another model's
  auto choose = [&](double max_overlap, int num_matches, std::size_t count) {
    return ChooseDetections([&](std::size_t i) -> const Match& { return matches[i]; }, [&](std::size_t i) -> const RefinedPose& { return poses[i]; }, count,
                            max_overlap, num_matches);
  };
  EXPECT_EQ(choose(0.5, 1, matches.size()), (std::vector<std::size_t>{2, 4}));
  EXPECT_EQ(choose(0.5, 2, matches.size()), (std::vector<std::size_t>{2, 0, 4}));
  EXPECT_EQ(choose(0.5, 0, 2), (std::vector<std::size_t>{1, 0}));
  // Overlaps not counted (max_overlap 1): every match its own place, in place-score order.
  EXPECT_EQ(choose(1.0, 0, matches.size()), (std::vector<std::size_t>{1, 3, 2, 0, 4}));
  EXPECT_TRUE(choose(0.5, 1, 0).empty());
}

TEST(MatchRefinement, RivalsAreRefinedOnlyWhenTheKeptOneEndsUnsure) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  // A view whose pose the kept refinement ends at with a score above kSureScore (0.77).
  const Eigen::Isometry3d truth = finest.views[2 * finest.views.size() / 3].camera_from_object;
  const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
  const CameraIntrinsics& k = f.range.camera;
  const double z = truth.translation().z();
  auto moved = [&](double px) {
    Eigen::Isometry3d p = truth;
    p.pretranslate(Eigen::Vector3d(px * z / k.fx, 0.5 * px * z / k.fy, 0));
    return p;
  };
  // One start on the plain background 80 px beside the teapot (nothing to pull it there), one
  // 3 px off it.
  const RefinedMatch lost = RefinedFrom(models, pyramid[0], k, moved(80));
  const RefinedMatch near = RefinedFrom(models, pyramid[0], k, moved(3));
  ASSERT_LT(lost.pose.score, 0.3);
  // The kept one lost: its rival wins, at the truth; the same poses on one thread and on two.
  std::vector<RefinedMatch> rivals = {lost, near, lost};
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, true), 1u);
  }
  EXPECT_GE(rivals[1].pose.score, kSureScore);
  EXPECT_LT(AngleDeg(rivals[1].pose.camera_from_object, truth), 1.0);
  EXPECT_LT(Reprojection(rivals[1].points, k, rivals[1].pose.camera_from_object, truth), 0.5);
  std::vector<RefinedMatch> on_two = {lost, near, lost};
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &on_two, true), 1u);
  }
  for (std::size_t i = 0; i < rivals.size(); ++i) {
    EXPECT_TRUE(rivals[i].pose.camera_from_object.matrix() == on_two[i].pose.camera_from_object.matrix()) << "rival " << i;
    EXPECT_EQ(rivals[i].pose.score, on_two[i].pose.score) << "rival " << i;
  }
  // The kept one sure: it stays, and its rival is not refined.
  rivals = {near, lost};
  EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, true), 0u);
  EXPECT_TRUE(KeptIsSure(rivals[0].pose));
  RefinedPose p;
  p.score = kSureScore;
  EXPECT_TRUE(KeptIsSure(p));
  p.score = kSureScore - 0.01;
  EXPECT_FALSE(KeptIsSure(p));
  EXPECT_TRUE(rivals[1].pose.camera_from_object.matrix() == lost.pose.camera_from_object.matrix());
  // With a depth that sees the teapot 80 px beside where the image shows it, and the wall behind
  // elsewhere: the sure kept one is refuted, and its rival there, which the depth agrees with, wins
  // (though the image does not; no turns, which would move it on the empty background), but only
  // in a pack whose range holds where the rival's refinement drifts to on the empty background;
  // with a depth of a wall far behind both (2 m: more than twice the teapot's distance), none does.
  const float wall_m = float(z + 0.25);
  cv::Mat beside = f.Render(moved(80)).depth;
  beside.setTo(wall_m, beside == 0);
  const DepthFrame there = MakeDepthFrame(beside), far_wall = MakeDepthFrame(cv::Mat(beside.size(), CV_32F, cv::Scalar(2.0f)));
  SearchModels wide = models;
  wide.pose_range.latitude_min_rad = -M_PI / 2;
  wide.pose_range.latitude_max_rad = M_PI / 2;
  wide.pose_range.distance_min_m = 0.1;
  wide.pose_range.distance_max_m = 2;
  rivals = {near, lost};
  EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, false, {}, &there), kRefuted);
  EXPECT_FALSE(InPoseRange(models, 0, rivals[1]));
  rivals = {near, lost};
  EXPECT_EQ(RefineKeptRivals(wide, 0, pyramid[0], k, &rivals, false, {}, &there), 1u);
  EXPECT_LT(CheckFreeSpace(rivals[1].points, rivals[1].pose.camera_from_object, k, there).share(), kSeenThroughShare);
  rivals = {near, lost};
  EXPECT_EQ(RefineKeptRivals(wide, 0, pyramid[0], k, &rivals, false, {}, &far_wall), kRefuted);
  // The depth that agrees with the kept one changes nothing.
  cv::Mat seen = f.Render(truth).depth;
  seen.setTo(wall_m, seen == 0);
  const DepthFrame agrees = MakeDepthFrame(seen);
  rivals = {near, lost};
  EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, true, {}, &agrees), 0u);
  EXPECT_TRUE(rivals[1].pose.camera_from_object.matrix() == lost.pose.camera_from_object.matrix());
}

TEST(MatchRefinement, APoseOutsideThePacksPoseRangeIsRefutedAndNoRivalTakesItsPlace) {
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const Eigen::Vector3d centre = finest.views.front().centre_m();
  // The camera at (longitude, latitude, distance) about the centre the views look at.
  auto at = [&](double longitude_deg, double latitude_deg, double distance_m) {
    RefinedMatch r;
    r.pose.camera_from_object = ViewPose{longitude_deg * M_PI / 180, latitude_deg * M_PI / 180, distance_m}.camera_from_object() * Eigen::Translation3d(-centre);
    return r;
  };
  for (const auto& v : finest.views) {
    RefinedMatch r;
    r.pose.camera_from_object = v.camera_from_object;
    ASSERT_TRUE(InPoseRange(models, 0, r)) << v.longitude_rad << " " << v.latitude_rad << " " << v.distance_m;
  }
  // The fixture's range: longitude +-0.6 rad (34.4 deg), latitude 0.3-0.7 rad (17.2-40.1 deg),
  // distance 0.45-0.6 m; the slacks 3%, 5 and 15 degrees.
  const double lon = 0.6 * 180 / M_PI, lat_lo = 0.3 * 180 / M_PI, lat_hi = 0.7 * 180 / M_PI;
  ASSERT_EQ(kRangeDistanceSlack, 0.03);
  EXPECT_TRUE(InPoseRange(models, 0, at(0, 30, 0.6 * 1.025)));
  EXPECT_FALSE(InPoseRange(models, 0, at(0, 30, 0.6 * 1.035)));
  EXPECT_TRUE(InPoseRange(models, 0, at(0, 30, 0.45 / 1.025)));
  EXPECT_FALSE(InPoseRange(models, 0, at(0, 30, 0.45 / 1.035)));
  EXPECT_TRUE(InPoseRange(models, 0, at(0, lat_hi + 4, 0.5)));
  EXPECT_FALSE(InPoseRange(models, 0, at(0, lat_hi + 6, 0.5)));
  EXPECT_TRUE(InPoseRange(models, 0, at(0, lat_lo - 4, 0.5)));
  EXPECT_FALSE(InPoseRange(models, 0, at(0, lat_lo - 6, 0.5)));
  // The longitude's slack, 15 degrees on the sphere, is 15 / cos(latitude) of longitude: 15 at the
  // equator, 17.3 at 30 degrees of latitude.
  for (const double latitude : {0.0, 30.0}) {
    SearchModels low = models;
    low.pose_range.latitude_min_rad = -0.7;
    const double slack = 15 / std::cos(latitude * M_PI / 180);
    EXPECT_TRUE(InPoseRange(low, 0, at(lon + slack - 1, latitude, 0.5))) << latitude;
    EXPECT_FALSE(InPoseRange(low, 0, at(lon + slack + 1, latitude, 0.5))) << latitude;
    EXPECT_TRUE(InPoseRange(low, 0, at(-lon - slack + 1, latitude, 0.5))) << latitude;
    EXPECT_FALSE(InPoseRange(low, 0, at(-lon - slack - 1, latitude, 0.5))) << latitude;
  }
  EXPECT_FALSE(InPoseRange(models, 0, at(180, 30, 0.5)));
  // At the pole every longitude is the same view.
  SearchModels to_the_pole = models;
  to_the_pole.pose_range.latitude_max_rad = M_PI / 2;
  EXPECT_TRUE(InPoseRange(to_the_pole, 0, at(180, 89.9, 0.5)));
  EXPECT_FALSE(InPoseRange(to_the_pole, 0, at(180, 60, 0.5)));
  // A range all round holds every longitude, and one that crosses +-180 degrees the ones beside it.
  SearchModels round = models;
  round.pose_range.longitude_min_rad = -M_PI;
  round.pose_range.longitude_max_rad = M_PI;
  EXPECT_TRUE(InPoseRange(round, 0, at(180, 30, 0.5)));
  EXPECT_TRUE(InPoseRange(round, 0, at(-90, 30, 0.5)));
  SearchModels behind = models;
  behind.pose_range.longitude_min_rad = 150 * M_PI / 180;
  behind.pose_range.longitude_max_rad = 210 * M_PI / 180;
  EXPECT_TRUE(InPoseRange(behind, 0, at(-170, 30, 0.5)));
  EXPECT_TRUE(InPoseRange(behind, 0, at(140, 30, 0.5)));
  EXPECT_FALSE(InPoseRange(behind, 0, at(120, 30, 0.5)));
  EXPECT_FALSE(InPoseRange(behind, 0, at(0, 30, 0.5)));
  // The teapot found where it is, in a pack whose distances end 15% short of it: the kept one is
  // refuted, and no rival is tried in its stead, not even one inside the range.
  const Eigen::Isometry3d truth = finest.views[2 * finest.views.size() / 3].camera_from_object;
  const auto pyramid = BuildGradientPyramid(f.Frame(truth), {1, 10.f});
  const CameraIntrinsics& k = f.range.camera;
  const double z = truth.translation().z();
  auto moved = [&](double px_x, double px_y, double nearer) {
    Eigen::Isometry3d p = truth;
    p.pretranslate(Eigen::Vector3d(px_x * z / k.fx, px_y * z / k.fy, -nearer * z));
    return p;
  };
  // 3 px off the teapot; on the plain background 80 px beside it (nothing to pull either there),
  // as far, or nearer by a third and higher in the image (which keeps it in the range's latitudes).
  const RefinedMatch found = RefinedFrom(models, pyramid[0], k, moved(3, 1.5, 0)), beside = RefinedFrom(models, pyramid[0], k, moved(80, 40, 0));
  const RefinedMatch nearer = RefinedFrom(models, pyramid[0], k, moved(80, -40, 0.3));
  std::vector<RefinedMatch> rivals = {found, beside};
  EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, false), 0u);
  SearchModels short_of_it = models;
  const double distance = (truth * centre).norm();
  short_of_it.pose_range.distance_max_m = distance / 1.15;
  short_of_it.pose_range.distance_min_m = 0.5 * distance;
  rivals = {found, beside};
  EXPECT_EQ(RefineKeptRivals(short_of_it, 0, pyramid[0], k, &rivals, false), kRefuted);
  ASSERT_TRUE(InPoseRange(short_of_it, 0, nearer));
  rivals = {found, nearer};
  EXPECT_EQ(RefineKeptRivals(short_of_it, 0, pyramid[0], k, &rivals, false), kRefuted);
  EXPECT_TRUE(rivals[1].pose.camera_from_object.matrix() == nearer.pose.camera_from_object.matrix());
  rivals = {found, nearer};
  EXPECT_EQ(RefineKeptRivals(models, 0, pyramid[0], k, &rivals, false), 0u);
}

TEST(MatchRefinement, RankingInTwoStagesGoesOnAsOneRefinementAndStopsOnlyTheFarBehind) {
  // The teapot at a view of the pack, searched with the matches the refinement ranks (16,
  // overlapping ones too): the matches that go on to the second stage end where one refinement
  // of them ends, to the bit; the ones another overlapping match leads by more than
  // kRankingLead after the first stage keep that stage's pose.
  Fixture& f = Shared();
  const SearchModels models(f.pack, "pack");
  const auto& finest = models.models[0].levels.front();
  const Eigen::Isometry3d truth = finest.views[finest.views.size() / 3].camera_from_object;
  const auto pyramid = BuildGradientPyramid(f.Frame(truth), {4, 10.f});
  SearchOptions o;
  o.min_score = 0.5;
  const std::vector<Match> matches = Search(models, pyramid, SearchOptionsForRefinement(o));
  ASSERT_GE(matches.size(), 3u);
  const CameraIntrinsics& k = f.range.camera;
  // No overlap counts above 1: every match goes on.
  const auto all = RefineForRanking(models, matches, pyramid[0], k, 1.0);
  ASSERT_EQ(all.size(), matches.size());
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const RefinedMatch one = RefineMatch(models, matches[i], pyramid[0], k, {}, kRankingPoints);
    EXPECT_TRUE(one.pose.camera_from_object.matrix() == all[i].pose.camera_from_object.matrix()) << "match " << i;
    EXPECT_EQ(one.pose.score, all[i].pose.score) << "match " << i;
  }
  // Every overlap counts: those led by more than kRankingLead stop after the first stage.
  RefineOptions first;
  first.iterations = kRankingFirstIterations;
  const auto ranked = RefineForRanking(models, matches, pyramid[0], k, 0.0);
  std::vector<RefinedMatch> stage1;
  for (const auto& m : matches) stage1.push_back(RefineMatch(models, m, pyramid[0], k, first, kRankingPoints));
  int stopped = 0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    bool led = false;
    for (std::size_t j = 0; j < matches.size(); ++j) {
      led = led || (j != i && stage1[j].pose.score > stage1[i].pose.score + kRankingLead && BoxIoU(matches[i].box, matches[j].box) > 0.0);
    }
    const RefinedMatch& expected = led || stage1[i].pose.converged ? stage1[i] : all[i];
    EXPECT_TRUE(expected.pose.camera_from_object.matrix() == ranked[i].pose.camera_from_object.matrix()) << "match " << i << (led ? " (led)" : "");
    stopped += led;
  }
  EXPECT_GT(stopped, 0) << "some of the matches should be far behind another at the same place";
  // The best match is one of those that went on, and about the best of all: a match stopped
  // after the first stage (more than kRankingLead behind there) can still end a little above it
  // (here 0.710 against 0.704, a match that joined when every view was tried at the places).
  std::size_t best = 0;
  for (std::size_t i = 1; i < ranked.size(); ++i) best = ranked[i].pose.score > ranked[best].pose.score ? i : best;
  EXPECT_EQ(ranked[best].pose.score, all[best].pose.score);
  for (const auto& r : all) EXPECT_LE(r.pose.score, ranked[best].pose.score + 0.01);
}

}  // namespace
}  // namespace protofind
