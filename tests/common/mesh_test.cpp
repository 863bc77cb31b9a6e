#include "common/mesh.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "common/sampling.h"

namespace protofind {
namespace {

Mesh UnitSquare() {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST(Mesh, AreaAndBox) {
  const Mesh m = UnitSquare();
  EXPECT_DOUBLE_EQ(SurfaceArea(m), 1.0);
  const AxisBox b = BoundingBox(m);
  EXPECT_EQ(b.size(), Eigen::Vector3d(1, 1, 0));
}

TEST(Mesh, ValidateRejectsBadMeshes) {
  Mesh empty;
  EXPECT_THROW(ValidateMesh(empty, "empty"), Error);
  Mesh nan = UnitSquare();
  nan.vertices[2].x() = std::nan("");
  EXPECT_THROW(ValidateMesh(nan, "nan"), Error);
  Mesh out_of_range = UnitSquare();
  out_of_range.faces[1][2] = 17;
  EXPECT_THROW(ValidateMesh(out_of_range, "index"), Error);
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  try {
    ValidateMesh(flat, "flat.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flat.obj"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("zero surface area"), std::string::npos);
  }
  EXPECT_NO_THROW(ValidateMesh(UnitSquare(), "ok"));
}

TEST(SurfaceSampler, UniformOverAreaAndDeterministic) {
  // Two triangles of very different size: the samples must split by area (9:1), not by count.
  Mesh m;
  m.vertices = {{0, 0, 0}, {3, 0, 0}, {0, 3, 0}, {10, 0, 0}, {11, 0, 0}, {10, 1, 0}};
  m.faces = {{0, 1, 2}, {3, 4, 5}};
  const SurfaceSampler s(m);
  const auto a = s.Sample(20000, 7);
  const auto b = s.Sample(20000, 7);
  EXPECT_EQ(a, b);
  int big = 0;
  for (const auto& p : a) big += p.x() < 5.0;
  EXPECT_NEAR(big / 20000.0, 0.9, 0.01);
  for (const auto& p : a) {
    if (p.x() < 5.0) {
      EXPECT_LE(p.x() + p.y(), 3.0 + 1e-9);
      EXPECT_GE(p.x(), -1e-12);
      EXPECT_GE(p.y(), -1e-12);
    }
  }
}

}  // namespace
}  // namespace protofind
