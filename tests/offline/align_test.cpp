#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <Eigen/LU>
#include <set>

#include "common/error.h"
#include "common/random.h"
#include "offline/align/alignment.h"
#include "offline/align/cube_rotations.h"
#include "offline/align/kdtree.h"
#include "offline/align/morph.h"
#include "offline/align/orientation.h"
#include "offline/align/surface_distance.h"
#include "offline/align/recovery.h"
#include "offline/database/kitchen.h"

namespace protofind {
namespace {

TEST(KdTree, EqualsBruteForceExactly) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Rng rng(seed);
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 3000; ++i) pts.emplace_back(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    // Duplicates and an integer grid make exact ties, which must go to the lower index.
    for (int i = 0; i < 200; ++i) pts.push_back(pts[rng.Below(pts.size())]);
    for (int x = 0; x < 6; ++x)
      for (int y = 0; y < 6; ++y)
        for (int z = 0; z < 6; ++z) pts.emplace_back(x * 0.25, y * 0.25, z * 0.25);
    const KdTree tree(pts, 1 + int(seed) * 4);
    for (int q = 0; q < 3000; ++q) {
      Eigen::Vector3d query(rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5));
      if (q % 3 == 0) query = Eigen::Vector3d(int(rng.Below(6)) * 0.25 + 0.125, int(rng.Below(6)) * 0.25, 0.125);  // equidistant
      if (q % 7 == 0) query = pts[rng.Below(pts.size())];
      const auto a = tree.Nearest(query);
      const auto b = BruteForceNearest(pts, query);
      ASSERT_EQ(a.index, b.index) << "seed " << seed << " query " << q;
      ASSERT_EQ(a.squared_distance, b.squared_distance) << "seed " << seed << " query " << q;
    }
  }
}

TEST(KdTree, SixDimensionsEqualBruteForceExactly) {
  Rng rng(4);
  std::vector<Vector6d> pts;
  for (int i = 0; i < 4000; ++i) {
    Vector6d p;
    for (int k = 0; k < 6; ++k) p[k] = k < 3 ? rng.Uniform(-1, 1) : 0.1 * std::round(rng.Uniform(-3, 3));  // ties in the last three
    pts.push_back(p);
  }
  for (int i = 0; i < 100; ++i) pts.push_back(pts[rng.Below(pts.size())]);
  const KdTree6 tree(pts, 6);
  for (int q = 0; q < 2000; ++q) {
    Vector6d query;
    for (int k = 0; k < 6; ++k) query[k] = rng.Uniform(-1.2, 1.2);
    if (q % 5 == 0) query = pts[rng.Below(pts.size())];
    const auto a = tree.Nearest(query);
    const auto b = BruteForceNearest(pts, query);
    ASSERT_EQ(a.index, b.index) << "query " << q;
    ASSERT_EQ(a.squared_distance, b.squared_distance) << "query " << q;
  }
}

TEST(CubeRotations, AProperGroupOf24) {
  const auto& r = CubeRotations();
  std::set<std::vector<int>> distinct;
  auto key = [](const Eigen::Matrix3d& m) {
    std::vector<int> k;
    for (int i = 0; i < 9; ++i) k.push_back(int(std::lround(m(i / 3, i % 3))));
    return k;
  };
  for (const auto& m : r) {
    EXPECT_NEAR(m.determinant(), 1.0, 1e-12);
    EXPECT_TRUE((m * m.transpose()).isIdentity(1e-12));
    distinct.insert(key(m));
  }
  EXPECT_EQ(distinct.size(), 24u);
  EXPECT_TRUE(r[0].isIdentity());
  for (const auto& a : r)
    for (const auto& b : r) EXPECT_TRUE(distinct.count(key(a * b))) << "closed under composition";
}

Mesh Model(const std::string& kind, int detail = 5) {
  Rng r(5);
  return kitchen::Build(kind, r, detail);
}

TEST(Alignment, RecoversKnownTransformsOnAFixedSeedSet) {
  int ok = 0, total = 0;
  for (const std::string kind : {"mug", "teapot", "pitcher", "frying pan"}) {
    const Mesh m = Model(kind);
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const RecoveryTrial t = RunRecoveryTrial(m, seed);
      ok += t.success;
      ++total;
      EXPECT_TRUE(t.success) << kind << " seed " << seed << ": error " << t.error_ratio << " of the diameter";
      if (kind != "frying pan") {  // the pan is nearly symmetric under a half turn
        EXPECT_LT(t.rotation_error_deg, 5.0) << kind << " seed " << seed;
      }
      EXPECT_LT(t.scale_error, 0.02) << kind << " seed " << seed;
    }
  }
  EXPECT_EQ(ok, total);
}

TEST(Alignment, SameAnswerForAnyThreadCount) {
  const Mesh a = Model("mug", 4), b = Model("cup", 6);
  AlignmentResult one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = AlignMeshes(a, b);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = AlignMeshes(a, b);
  }
  EXPECT_EQ(one.rotation, two.rotation);
  EXPECT_EQ(one.translation, two.translation);
  EXPECT_EQ(one.scale, two.scale);
  EXPECT_EQ(one.summed_distance_m, two.summed_distance_m);
  EXPECT_EQ(one.start, two.start);
}

TEST(Alignment, BadMeshesAreInputErrors) {
  const Mesh good = Model("mug", 2);
  Mesh empty;
  Mesh point;
  point.vertices = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  point.faces = {{0, 1, 2}};
  Mesh nan = good;
  nan.vertices[3].x() = std::nan("");
  for (const Mesh* bad : {&empty, &point, &nan}) {
    EXPECT_THROW(AlignMeshes(*bad, good), Error);
    EXPECT_THROW(AlignMeshes(good, *bad), Error);
  }
  AlignOptions o;
  o.trim = 0.9;
  EXPECT_THROW(AlignMeshes(good, good, o), Error);
}

TEST(Morph, LiesBetweenSourceAndDestination) {
  const Mesh a = Model("mug", 5), b = Model("cup", 6);
  const AlignmentResult al = AlignMeshes(a, b);
  Mesh aligned = a;
  TransformMesh(al.target_from_source(), &aligned);

  // Without refinement a morph is exactly the source mesh with moved vertices; eps 1 is the
  // aligned source itself.
  MorphOptions exact;
  exact.eps = {1.0, 0.0};
  exact.max_edge_ratio = 0.0;
  const auto plain = MorphMeshes(a, b, al, exact);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_EQ(plain[0].mesh.faces, a.faces);
  for (std::size_t i = 0; i < aligned.vertices.size(); ++i) {
    ASSERT_TRUE(plain[0].mesh.vertices[i].isApprox(aligned.vertices[i], 1e-12)) << "eps 1 is the aligned source";
  }

  const auto morphs = MorphMeshes(a, b, al);  // eps 0.5, refined source
  ASSERT_EQ(morphs.size(), 1u);
  EXPECT_GE(morphs[0].mesh.num_faces(), a.num_faces());
  EXPECT_NEAR(SurfaceArea(Subdivide(a)), SurfaceArea(a), 1e-12) << "refinement keeps the surface";
  const double between = ChamferDistance(aligned, b, 20000);
  const double to_src = ChamferDistance(morphs[0].mesh, aligned, 20000), to_dst = ChamferDistance(morphs[0].mesh, b, 20000);
  EXPECT_GT(to_src, 0.25 * between);
  EXPECT_LT(to_src, 0.75 * between);
  EXPECT_GT(to_dst, 0.25 * between);
  EXPECT_LT(to_dst, 0.75 * between);
  EXPECT_EQ(morphs[0].collapsed_faces, 0u);

  MorphOptions bad;
  bad.eps = {1.5};
  EXPECT_THROW(MorphMeshes(a, b, al, bad), Error);
  bad.eps = {};
  EXPECT_THROW(MorphMeshes(a, b, al, bad), Error);
}

// The volume enclosed by a part, by its winding (positive when its faces face out).
double SignedVolume(const Mesh& m, const std::vector<std::uint32_t>& part, std::uint32_t which, const std::vector<std::int8_t>* signs) {
  double v = 0;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    if (part[i] != which) continue;
    const auto& f = m.faces[i];
    v += (signs ? (*signs)[i] : 1) * m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
  }
  return v;
}

TEST(Orientation, PartsWoundInsideOutAreTakenAsFacingOut) {
  // A mug and a cup side by side, every second part of them wound inside out.
  Mesh m = Model("mug", 4);
  Mesh cup = Model("cup", 4);
  TransformMesh(Eigen::Affine3d(Eigen::Translation3d(0.3, 0.0, 0.0)), &cup);
  AppendMesh(cup, &m);
  std::size_t parts = 0;
  const auto part = ConnectedParts(m, &parts);
  ASSERT_GE(parts, 4u);
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    if (part[i] % 2 == 1) std::swap(m.faces[i][1], m.faces[i][2]);
  }
  const auto signs = OutwardSigns(m);
  ASSERT_EQ(signs.size(), m.faces.size());
  for (std::uint32_t p = 0; p < parts; ++p) {
    const double as_wound = SignedVolume(m, part, p, nullptr), outward = SignedVolume(m, part, p, &signs);
    if (std::abs(as_wound) < 1e-9) continue;  // an open part encloses nothing: no test of its sign
    EXPECT_GT(outward, 0.0) << "part " << p << " of " << parts << " (" << as_wound << " m^3 as wound)";
  }
  // Vertex normals with the signs point away from the part's inside: at the mug's widest places
  // across y (its handle is on +x) the wall's normals point along +-y.
  const auto normals = VertexNormals(m, &signs);
  const AxisBox box = BoundingBox(Model("mug", 4));
  int outward = 0, total = 0;
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    const Eigen::Vector3d& p = m.vertices[v];
    if (p.x() > box.max.x() || std::abs(p.y()) < box.max.y() - 0.001) continue;
    ++total;
    outward += normals[v].y() * (p.y() > 0 ? 1 : -1) > 0.5;
  }
  ASSERT_GT(total, 4);
  EXPECT_GE(outward, 0.9 * total);
}

TEST(Morph, AgainstAScaledCopyIsTheExactMidway) {
  // Known correspondences: a thin-walled mug against itself scaled by 6% about its centre; the
  // exact eps-0.5 morph is the copy scaled by 3%. The walls (3 mm) are thinner than the offset in
  // places, so nearest points alone pair the inner wall of one with the outer wall of the other.
  const Mesh destination = Model("mug", 5);
  const Eigen::Vector3d centre = BoundingBox(destination).center();
  Mesh source = destination, exact = destination;
  for (auto& v : source.vertices) v = centre + 1.06 * (v - centre);
  for (auto& v : exact.vertices) v = centre + 1.03 * (v - centre);
  const double between = ChamferDistance(source, destination, 20000);
  const auto ours = MorphMeshes(source, destination, AlignmentResult{});
  ASSERT_EQ(ours.size(), 1u);
  EXPECT_LT(ChamferDistance(ours[0].mesh, exact, 20000), 0.02 * between);
  EXPECT_EQ(ours[0].collapsed_faces, 0u);
}

TEST(SurfaceDistance, EqualsTheClosestPointOverEveryTriangle) {
  Rng rng(5);
  const Mesh mesh = kitchen::Build("teapot", rng, 2);
  const SurfaceDistance distance(mesh);
  const auto box = BoundingBox(mesh);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p = box.min + (box.max - box.min).cwiseProduct(Eigen::Vector3d(rng.Uniform(), rng.Uniform(), rng.Uniform())) * 1.4 -
                              0.2 * (box.max - box.min);
    double best = 1e9;
    for (const auto& f : mesh.faces) {
      best = std::min(best, (ClosestPointOnTriangle(p, mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]]) - p).norm());
    }
    ASSERT_NEAR(distance(p), best, 1e-9) << i;
  }
  // The closest point of a triangle, region by region.
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(ClosestPointOnTriangle({0.2, 0.2, 1}, a, b, c).isApprox(Eigen::Vector3d(0.2, 0.2, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({-1, -1, 0}, a, b, c).isApprox(a));
  EXPECT_TRUE(ClosestPointOnTriangle({0.5, -1, 0}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({1, 1, 0}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
  EXPECT_NEAR(ChamferDistance(mesh, mesh, 5000), 0.0, 1e-12) << "identical meshes: no estimator floor";
}

}  // namespace
}  // namespace protofind
