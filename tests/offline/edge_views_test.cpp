#include "offline/views/edge_views.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "common/error.h"
#include "common/random.h"
#include "offline/database/shapes.h"
#include "offline/views/view_sampling.h"

namespace protofind {
namespace {

const CameraIntrinsics kCamera{500, 500, 320, 240, 640, 480};

// Seen from above one corner: of a cube's 12 edges, the 3 meeting at the far, lower corner are hidden.
TEST(EdgeViews, CubeFromACornerShowsNineEdges) {
  const Mesh cube = shapes::Box({0, 0, 0}, {0.1, 0.1, 0.1});
  const EdgeViewRenderer r(cube);
  EXPECT_EQ(r.crease_edges(), 12u) << "the diagonals of the faces are flat, not edges";
  const ViewPose view{M_PI / 4, 0.6, 0.5};
  const auto features = r.Render(view.camera_from_object(), kCamera);
  ASSERT_FALSE(features.empty());
  // Which cube edges have visible samples: an edge is the set of points with two coordinates at
  // +-0.05.
  std::map<std::string, int> seen;
  for (const auto& f : features) {
    std::string key;
    for (int k = 0; k < 3; ++k) key += std::abs(std::abs(f.point_m[k]) - 0.05f) < 1e-4f ? (f.point_m[k] > 0 ? '+' : '-') : '*';
    seen[key]++;
  }
  EXPECT_EQ(seen.size(), 9u);
  // The hidden corner is (-x, -y, -z) for a camera at +x +y above: its three edges are absent.
  for (const std::string hidden : {"--*", "-*-", "*--"}) EXPECT_EQ(seen.count(hidden), 0u) << hidden;
  for (const auto& [edge, n] : seen) EXPECT_GT(n, 10) << edge;
}

TEST(EdgeViews, ObjectBehindAnotherIsHidden) {
  Mesh scene = shapes::Box({0, 0, 0}, {0.2, 0.2, 0.2});         // in front
  shapes::Add(&scene, shapes::Box({-0.5, 0, 0}, {0.1, 0.1, 0.1}));  // behind it, along -x
  const EdgeViewRenderer r(scene);
  const ViewPose view{0.0, 0.0, 1.0};  // camera on +x looking toward -x
  for (const auto& f : r.Render(view.camera_from_object(), kCamera)) {
    EXPECT_GT(f.point_m.x(), -0.3f) << "an edge of the hidden box shows at " << f.point_m.transpose();
  }
  // From the side both boxes show.
  int far_box = 0;
  for (const auto& f : r.Render(ViewPose{M_PI / 2, 0.0, 1.5}.camera_from_object(), kCamera)) far_box += f.point_m.x() < -0.3f;
  EXPECT_GT(far_box, 50);
}

TEST(EdgeViews, VisibilityEqualsBruteForceRayCasting) {
  Rng g(4);
  Mesh mesh = shapes::Box({0, 0, 0}, {0.1, 0.2, 0.1});
  shapes::Add(&mesh, shapes::Moved(shapes::Ellipsoid({0, 0, 0}, 0.05, 0.05, 0.08, 12, 8), {0.12, 0.05, 0}));
  shapes::Add(&mesh, shapes::Box({-0.1, -0.15, 0.05}, {0.05, 0.05, 0.2}));
  const EdgeViewRenderer r(mesh);
  int agree = 0, total = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d eye(g.Uniform(-1, 1), g.Uniform(-1, 1), g.Uniform(-1, 1));
    const Eigen::Vector3d target(g.Uniform(-0.15, 0.2), g.Uniform(-0.2, 0.15), g.Uniform(-0.1, 0.15));
    const Eigen::Vector3d e = eye.normalized() * 0.8;
    // Points on the surface matter; aim at a vertex neighbourhood and at free space alike.
    const Eigen::Vector3d p = i % 2 ? Eigen::Vector3d(mesh.vertices[g.Below(mesh.vertices.size())]) : target;
    agree += r.Visible(p, e) == VisibleBruteForce(mesh, p, e);
    ++total;
  }
  EXPECT_GE(agree, total - 3) << "float rays may differ only at grazing contacts";
}

TEST(EdgeViews, CreaseThresholdAndSilhouettes) {
  // A 12-sided cylinder: neighbouring sides meet at 30 degrees; the rims are 90 degrees.
  std::vector<Eigen::Vector2d> profile = {{0, 0}, {0.05, 0}, {0.05, 0.1}, {0, 0.1}};
  const Mesh cylinder = shapes::Lathe(profile, 12);
  EdgeViewOptions strict;
  strict.crease_deg = 29.0;
  strict.skip_facets = false;
  EdgeViewOptions loose;
  loose.crease_deg = 31.0;
  EXPECT_EQ(EdgeViewRenderer(cylinder, strict).crease_edges(), 12u + 24u) << "sides and rims";
  EXPECT_EQ(EdgeViewRenderer(cylinder, loose).crease_edges(), 24u) << "rims only";
  // Its sides are the facets of a curved surface: by default (skip_facets) the crease angle
  // rises above them, from 29 as from 30.
  strict.skip_facets = true;
  const EdgeViewRenderer facets(cylinder, strict);
  EXPECT_EQ(facets.crease_edges(), 24u) << "rims only";
  EXPECT_GT(facets.crease_deg(), 30.0);
  EXPECT_LT(facets.crease_deg(), 45.0);
  // Finely divided (64 sides, 5.6 degrees) the sides are no creases at any setting, and a box's
  // 90-degree edges are real: neither moves the crease angle.
  EXPECT_EQ(EdgeViewRenderer(shapes::Lathe(profile, 64)).crease_deg(), 30.0);
  EXPECT_EQ(EdgeViewRenderer(shapes::Box({0, 0, 0}, {0.1, 0.2, 0.3})).crease_deg(), 30.0);
  // A smooth sphere has no creases; what shows is its contour.
  const Mesh sphere = shapes::Ellipsoid({0, 0, 0}, 0.05, 0.05, 0.05, 48, 24);
  const EdgeViewRenderer r(sphere);
  EXPECT_EQ(r.crease_edges(), 0u);
  const auto features = r.Render(ViewPose{0.3, 0.2, 0.5}.camera_from_object(), kCamera);
  ASSERT_GT(features.size(), 100u);
  for (const auto& f : features) {
    EXPECT_TRUE(f.silhouette);
    // The contour of a sphere of radius 5 cm at 0.5 m is a circle of about 50 px around the centre.
    EXPECT_NEAR((f.pixel - Eigen::Vector2f(320, 240)).norm(), 50.3f, 3.0f);
  }
  EXPECT_THROW(EdgeViewRenderer(sphere, EdgeViewOptions{200, 1, true}), Error);
}

TEST(EdgeViews, FacetAwareCreaseAngleRisesOnlyAboveAClusterOfBends) {
  // Bends (degrees) with their edge lengths.
  auto crease = [](const std::vector<std::pair<double, double>>& bends, double base) {
    std::vector<double> deg, len;
    for (const auto& [d, l] : bends) {
      deg.push_back(d);
      len.push_back(l);
    }
    return FacetAwareCreaseDeg(deg, len, base);
  };
  // Facets at 34-36 degrees, a fifth of the length; flat and 90-degree edges besides: 3 degrees
  // above the cluster's top.
  EXPECT_DOUBLE_EQ(crease({{0, 5}, {34, 1}, {36, 1}, {90, 2}}, 30), 39.0);
  // A finely meshed scan: bends thinning out from flat (the YCB mug's kind): no cluster.
  std::vector<std::pair<double, double>> scan;
  for (int d = 0; d <= 90; ++d) scan.push_back({d + 0.5, std::exp(-d / 10.0)});
  EXPECT_EQ(crease(scan, 30), 30.0);
  // A cluster wholly under the base angle is left alone, and too small a one (under a tenth).
  EXPECT_EQ(crease({{0, 5}, {20, 3}, {90, 2}}, 30), 30.0);
  EXPECT_EQ(crease({{0, 20}, {35, 1}, {90, 2}}, 30), 30.0);
  // Bends of 55 degrees are real edges (a hexagonal prism's are 60); nothing to go by: the base.
  EXPECT_EQ(crease({{0, 5}, {55, 3}, {90, 2}}, 30), 30.0);
  EXPECT_EQ(crease({}, 30), 30.0);
}

TEST(EdgeViews, RayPacketsGiveTheSameFeatures) {
  Mesh mesh = shapes::Ellipsoid({0, 0, 0.05}, 0.05, 0.04, 0.05, 24, 12);
  shapes::Add(&mesh, shapes::Box({0.02, 0.03, 0.02}, {0.04, 0.04, 0.04}));
  EdgeViewOptions single;
  single.ray_packets = false;
  const EdgeViewRenderer a(mesh), b(mesh, single);
  for (const ViewPose& v : {ViewPose{0.2, 0.3, 0.4}, ViewPose{2.0, -0.2, 0.3}, ViewPose{4.0, 1.2, 0.5}}) {
    const auto fa = a.Render(v.camera_from_object(), kCamera);
    const auto fb = b.Render(v.camera_from_object(), kCamera);
    ASSERT_EQ(fa.size(), fb.size());
    ASSERT_GT(fa.size(), 50u);
    for (std::size_t i = 0; i < fa.size(); ++i) {
      ASSERT_EQ(fa[i].pixel, fb[i].pixel) << i;
      ASSERT_EQ(fa[i].point_m, fb[i].point_m) << i;
    }
  }
}

TEST(EdgeViews, OnePerPixelKeepsEachPixelsFirstVisibleSample) {
  // A dense sphere behind a box: many samples per pixel on the coarse camera, some hidden.
  Mesh mesh = shapes::Ellipsoid({0, 0, 0.05}, 0.05, 0.05, 0.05, 64, 32);
  shapes::Add(&mesh, shapes::Box({0.04, 0.0, 0.02}, {0.02, 0.06, 0.04}));
  EdgeViewOptions all;
  all.one_per_pixel = false;
  const EdgeViewRenderer dense(mesh, all), sparse(mesh);
  const CameraIntrinsics coarse{125, 125, 79.5, 59.5, 160, 120};
  for (const ViewPose& v : {ViewPose{0.0, 0.3, 0.4}, ViewPose{2.0, -0.2, 0.3}}) {
    const auto every = dense.Render(v.camera_from_object(), coarse);
    std::vector<EdgeFeature> hidden;
    const auto kept = sparse.Render(v.camera_from_object(), coarse, &hidden);
    std::map<std::pair<int, int>, std::size_t> first;  // pixel -> first visible sample of `every`
    for (std::size_t i = 0; i < every.size(); ++i) first.try_emplace({int(every[i].pixel.x()), int(every[i].pixel.y())}, i);
    ASSERT_EQ(kept.size(), first.size());
    ASSERT_LT(kept.size(), every.size()) << "the dense sphere has pixels with several samples";
    std::vector<std::size_t> expected;
    for (const auto& [pixel, i] : first) expected.push_back(i);
    std::sort(expected.begin(), expected.end());
    for (std::size_t j = 0; j < kept.size(); ++j) {
      ASSERT_EQ(kept[j].pixel, every[expected[j]].pixel) << j;
      ASSERT_EQ(kept[j].point_m, every[expected[j]].point_m) << j;
    }
    EXPECT_GT(hidden.size(), 0u);
  }
}

TEST(EdgeViews, BackFaceCullingAndWeldingKeepTheFeatures) {
  // A closed solid (a lathe with caps) and an open one (a bowl-like shell), with the closed one's
  // vertices split along a seam as texture seams split them: welding must not turn the seam into
  // edges, and culling must give exactly the features of plain ray casting.
  Mesh closed = shapes::Lathe({{0, 0}, {0.04, 0}, {0.05, 0.05}, {0.03, 0.1}, {0, 0.1}}, 40);
  Mesh split;
  for (const auto& f : closed.faces) {
    for (int k = 0; k < 3; ++k) {
      split.vertices.push_back(closed.vertices[f[std::size_t(k)]]);
    }
    const auto n = std::uint32_t(split.vertices.size());
    split.faces.push_back({n - 3, n - 2, n - 1});
  }
  Mesh open = shapes::Lathe({{0.0, 0.0}, {0.04, 0.01}, {0.06, 0.05}}, 32);
  shapes::Add(&split, shapes::Moved(open, {0.12, 0, 0}));
  EdgeViewOptions plain;
  plain.cull_back_faces = false;
  const EdgeViewRenderer culled(split), reference(split, plain), unsplit(closed);
  EXPECT_EQ(unsplit.crease_edges(), culled.crease_edges() - EdgeViewRenderer(shapes::Moved(open, {0.12, 0, 0})).crease_edges())
      << "the split copy has the same creases as the welded one";
  for (const ViewPose& v : {ViewPose{0.2, 0.3, 0.5}, ViewPose{2.0, -0.4, 0.4}, ViewPose{4.0, 1.3, 0.6}, ViewPose{1.0, 0.0, 0.45}}) {
    const auto a = culled.Render(v.camera_from_object(), kCamera);
    const auto b = reference.Render(v.camera_from_object(), kCamera);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_GT(a.size(), 50u);
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].pixel, b[i].pixel) << i;
      ASSERT_EQ(a[i].point_m, b[i].point_m) << i;
    }
  }
}

}  // namespace
}  // namespace protofind
