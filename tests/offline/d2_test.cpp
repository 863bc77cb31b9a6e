#include "offline/select/d2.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "offline/database/kitchen.h"
#include "offline/database/shapes.h"
#include "offline/select/histogram_distance.h"

namespace protofind {
namespace {

// Splits every triangle into four: the same surface with four times the faces.
Mesh Subdivide(const Mesh& m) {
  Mesh out;
  out.vertices = m.vertices;
  for (const auto& f : m.faces) {
    const auto base = static_cast<std::uint32_t>(out.vertices.size());
    out.vertices.push_back(0.5 * (m.vertices[f[0]] + m.vertices[f[1]]));
    out.vertices.push_back(0.5 * (m.vertices[f[1]] + m.vertices[f[2]]));
    out.vertices.push_back(0.5 * (m.vertices[f[2]] + m.vertices[f[0]]));
    out.faces.push_back({f[0], base, base + 2});
    out.faces.push_back({base, f[1], base + 1});
    out.faces.push_back({base + 2, base + 1, f[2]});
    out.faces.push_back({base, base + 1, base + 2});
  }
  return out;
}

Mesh TestMug(int detail = 5) {
  Rng rng(42);
  return kitchen::Build("mug", rng, detail);
}

double Chi2(const Mesh& a, const Mesh& b, std::uint64_t seed_b = 1) {
  D2Options o;
  D2Options ob = o;
  ob.seed = seed_b;
  return Distance(HistogramDistance::kChiSquared, ComputeD2(a, o).pdf, ComputeD2(b, ob).pdf);
}

TEST(D2, HistogramIsNormalisedAndDeterministic) {
  const Mesh m = TestMug();
  const D2Histogram a = ComputeD2(m);
  const D2Histogram b = ComputeD2(m);
  EXPECT_EQ(a.pdf, b.pdf);
  double sum = 0;
  for (double v : a.pdf) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_GT(a.mean_distance_m, 0.02);
  EXPECT_LT(a.mean_distance_m, 0.2);
  EXPECT_GT(a.mode_distance_m, 0.0);
}

TEST(D2, InvariantToRotationScaleAndTessellation) {
  const Mesh m = TestMug();
  // What sampling noise alone gives: the same mesh with another seed.
  const double noise = Chi2(m, m, 2);

  Mesh rotated = m;
  TransformMesh(Eigen::Affine3d(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())), &rotated);
  Mesh scaled = m;
  TransformMesh(Eigen::Affine3d(Eigen::Scaling(3.7)), &scaled);
  const Mesh finer = Subdivide(m);

  const double other = Chi2(m, [] { Rng r(42); return kitchen::Build("bottle", r, 5); }());
  EXPECT_LT(Chi2(m, rotated, 2), 3 * noise + 1e-4);
  EXPECT_LT(Chi2(m, scaled, 2), 3 * noise + 1e-4);
  EXPECT_LT(Chi2(m, finer, 2), 3 * noise + 1e-4);
  EXPECT_GT(other, 20 * noise) << "a bottle must differ from a mug far more than noise";
  // The mean distance carries the scale that the histogram divides out.
  EXPECT_NEAR(ComputeD2(scaled).mean_distance_m / ComputeD2(m).mean_distance_m, 3.7, 0.05);
}

TEST(D2, CoarserTessellationOfTheSameShapeStaysClose) {
  Rng a(3), b(3);
  const Mesh coarse = kitchen::Build("bowl", a, 3);
  const Mesh fine = kitchen::Build("bowl", b, 7);
  Rng c(3);
  const Mesh plate = kitchen::Build("plate", c, 5);
  EXPECT_LT(Chi2(coarse, fine), 0.5 * Chi2(fine, plate));
}

TEST(D2, BadOptionsAndMeshes) {
  D2Options o;
  o.bins = 2;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.pairs = 10;
  EXPECT_THROW(o.Check(), Error);
  Mesh point;
  point.vertices = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  point.faces = {{0, 1, 2}};
  EXPECT_THROW(ComputeD2(point), Error);
}

TEST(HistogramDistance, Properties) {
  const std::vector<double> a = {0.5, 0.5, 0.0, 0.0};
  const std::vector<double> b = {0.0, 0.0, 0.5, 0.5};
  const std::vector<double> c = {0.25, 0.25, 0.25, 0.25};
  for (const std::string name : {"l1-pdf", "l1-cdf", "chi2", "bhattacharyya"}) {
    const auto d = ParseHistogramDistance(name);
    EXPECT_EQ(ToString(d), name);
    EXPECT_NEAR(Distance(d, a, a), 0.0, 1e-12) << name;
    EXPECT_NEAR(Distance(d, a, b), Distance(d, b, a), 1e-12) << name;
    EXPECT_GT(Distance(d, a, b), Distance(d, a, c)) << name;
  }
  EXPECT_DOUBLE_EQ(Distance(HistogramDistance::kL1Pdf, a, b), 2.0);
  EXPECT_DOUBLE_EQ(Distance(HistogramDistance::kChiSquared, a, b), 1.0);
  EXPECT_DOUBLE_EQ(Distance(HistogramDistance::kBhattacharyya, a, b), 1.0);
  EXPECT_THROW(ParseHistogramDistance("euclid"), Error);
}

}  // namespace
}  // namespace protofind
