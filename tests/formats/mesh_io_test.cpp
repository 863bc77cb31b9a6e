#include "formats/mesh_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

// A tetrahedron with different extents along x, y and z (0.1, 0.2, 0.3 m), so that any wrong
// scale or axis shows in its bounding box.
Mesh Asymmetric() {
  Mesh m;
  m.vertices = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.2, 0}, {0, 0, 0.3}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

void ExpectSize(const Mesh& m, double x, double y, double z, const std::string& what) {
  const Eigen::Vector3d s = BoundingBox(m).size();
  EXPECT_NEAR(s.x(), x, 1e-5) << what;
  EXPECT_NEAR(s.y(), y, 1e-5) << what;
  EXPECT_NEAR(s.z(), z, 1e-5) << what;
}

struct Case {
  std::string ext;
  double metres_per_unit;
  std::string up;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.ext << " " << c.metres_per_unit << " m/unit " << c.up; }

class FormatTest : public ::testing::TestWithParam<Case> {};

// Formats that state their unit and up axis come back canonical with "auto".
TEST_P(FormatTest, SelfDescribingFormatsLoadCanonical) {
  const Case c = GetParam();
  testing::TempDir dir;
  const fs::path file = dir / ("model" + c.ext);
  WriteMesh(file, Asymmetric(), {c.metres_per_unit, c.up});
  const LoadedMesh loaded = LoadMesh(file);
  ExpectSize(loaded.mesh, 0.1, 0.2, 0.3, c.ext);
  EXPECT_EQ(loaded.report.units_from, "file") << c.ext;
  EXPECT_EQ(loaded.report.up_axis_from, "file") << c.ext;
  EXPECT_EQ(loaded.report.triangles, 4u);
  EXPECT_NEAR(BoundingBox(loaded.mesh).min.z(), 0.0, 1e-12) << "rests on the plane";
}

INSTANTIATE_TEST_SUITE_P(Formats, FormatTest,
                         ::testing::Values(Case{".glb", 1.0, "+y"}, Case{".gltf", 1.0, "+y"},
                                           Case{".dae", 0.01, "+z"}, Case{".dae", 0.001, "+y"},
                                           Case{".dae", 1.0, "+z"}, Case{".fbx", 0.01, "+y"}),
                         [](const auto& p) {
                           std::string n = p.param.ext.substr(1) + "_" + std::to_string(p.index);
                           return n;
                         });

class PlainFormatTest : public ::testing::TestWithParam<std::string> {};

// OBJ, PLY, STL and OFF say nothing about units and axes: defaults apply, options override.
TEST_P(PlainFormatTest, UnitsAndAxisFromOptions) {
  const std::string ext = GetParam();
  testing::TempDir dir;
  const fs::path file = dir / ("model" + ext);
  WriteMesh(file, Asymmetric(), {0.01, "+y"});  // centimetres, Y up
  const LoadedMesh as_is = LoadMesh(file);
  EXPECT_EQ(as_is.report.units_from, "default");
  ExpectSize(as_is.mesh, 10, 30, 20, ext + " read as metres, Z up");
  MeshLoadOptions o;
  o.units = "cm";
  o.up_axis = "+y";
  const LoadedMesh fixed = LoadMesh(file, o);
  ExpectSize(fixed.mesh, 0.1, 0.2, 0.3, ext + " with --units cm --up-axis +y");
  EXPECT_EQ(fixed.report.units_from, "option");
  EXPECT_DOUBLE_EQ(fixed.report.metres_per_unit, 0.01);
  o.units = "0.01";  // a plain number works the same
  ExpectSize(LoadMesh(file, o).mesh, 0.1, 0.2, 0.3, ext + " with --units 0.01");
}

INSTANTIATE_TEST_SUITE_P(Formats, PlainFormatTest, ::testing::Values(".obj", ".ply", ".stl", ".off"),
                         [](const auto& p) { return p.param.substr(1); });

TEST(MeshIo, EveryAxisOptionGivesAProperRotation) {
  testing::TempDir dir;
  const fs::path file = dir / "m.obj";
  WriteMesh(file, Asymmetric());
  for (const std::string axis : {"+x", "-x", "+y", "-y", "+z", "-z"}) {
    MeshLoadOptions o;
    o.up_axis = axis;
    const LoadedMesh m = LoadMesh(file, o);
    const double extent_up = axis.back() == 'x' ? 0.1 : axis.back() == 'y' ? 0.2 : 0.3;
    EXPECT_NEAR(BoundingBox(m.mesh).size().z(), extent_up, 1e-6) << axis;
    EXPECT_NEAR(SurfaceArea(m.mesh), SurfaceArea(Asymmetric()), 1e-6) << axis << " must not scale";
  }
}

void ExpectInputError(const fs::path& file, const MeshLoadOptions& o, const std::string& needle) {
  try {
    LoadMesh(file, o);
    FAIL() << "expected an error for " << file;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  }
}

TEST(MeshIo, BadFilesGiveClearErrors) {
  testing::TempDir dir;
  ExpectInputError(dir / "missing.obj", {}, "no such file");
  WriteFileAtomic(dir / "empty.stl", "");
  ExpectInputError(dir / "empty.stl", {}, "empty");
  WriteFileAtomic(dir / "garbage.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 99999\nproperty float x\nend_header\n\x01\x02");
  ExpectInputError(dir / "garbage.ply", {}, "garbage.ply");
  Mesh nan = Asymmetric();
  nan.vertices[2].y() = std::numeric_limits<double>::quiet_NaN();
  WriteMesh(dir / "nan.stl", nan);  // binary STL keeps the NaN bits as they are
  ExpectInputError(dir / "nan.stl", {}, "not finite");
  WriteFileAtomic(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  ExpectInputError(dir / "flat.obj", {}, "zero surface area");
  WriteFileAtomic(dir / "points.obj", "v 0 0 0\nv 1 0 0\n");
  ExpectInputError(dir / "points.obj", {}, "points.obj");

  // A binary STL that claims more triangles than it holds.
  WriteMesh(dir / "cut.stl", Asymmetric());
  std::string bytes = ReadFileBytes(dir / "cut.stl");
  bytes.resize(bytes.size() - 60);
  WriteFileAtomic(dir / "cut.stl", bytes);
  ExpectInputError(dir / "cut.stl", {}, "cut.stl");

  // An OFF file with a NUL byte in a face line: assimp 5.2 aborts on it (an assertion in its
  // triangulation). It reads in a child process, so this is an InputError here, and the mesh
  // beside it still loads.
  using namespace std::string_literals;
  WriteFileAtomic(dir / "nul.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2\0 3\n3 1 2 3\n"s);
  ExpectInputError(dir / "nul.off", {}, "the mesh reader (assimp) failed on it");
  WriteFileAtomic(dir / "good.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n");
  EXPECT_EQ(LoadMesh(dir / "good.off").mesh.faces.size(), 4u);
}

TEST(MeshIo, LoadsFromManyThreadsAtOnce) {
  // Each load through assimp forks its own reader: loads from eight threads at once, damaged
  // files among them, each give what one load alone gives (a reader holds no other's pipe open).
  testing::TempDir dir;
  const Mesh mesh = Asymmetric();
  for (const char* ext : {".obj", ".stl", ".off", ".glb"}) WriteMesh(dir / (std::string("m") + ext), mesh);
  using namespace std::string_literals;
  WriteFileAtomic(dir / "bad.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2\0 3\n3 1 2 3\n"s);
  const std::vector<std::string> names = {"m.obj", "bad.off", "m.stl", "m.off", "m.glb", "bad.off", "m.obj", "m.glb"};
  std::vector<std::size_t> faces(names.size());
  std::vector<std::string> errors(names.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < names.size(); ++i) {
    threads.emplace_back([&, i] {
      for (int round = 0; round < 3; ++round) {
        try {
          faces[i] = LoadMesh(dir / names[i]).mesh.faces.size();
        } catch (const Error& e) {
          errors[i] = e.what();
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == "bad.off") {
      EXPECT_NE(errors[i].find("the mesh reader (assimp) failed on it"), std::string::npos) << errors[i];
    } else {
      EXPECT_EQ(errors[i], "") << names[i];
      EXPECT_EQ(faces[i], mesh.faces.size()) << names[i];
    }
  }
}

TEST(MeshIo, PlyEncodingsAndPolygonsReadTheSame) {
  testing::TempDir dir;
  // A unit square as one quad plus a skipped extra property and element, in three encodings.
  const std::string header_tail =
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "element face 1\nproperty list uchar int vertex_indices\nelement extra 1\nproperty list uchar uchar junk\nend_header\n";
  WriteFileAtomic(dir / "ascii.ply", "ply\nformat ascii 1.0\n" + header_tail + "0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3\n2 7 7\n");
  auto binary = [&](bool big) {
    std::string b = "ply\nformat " + std::string(big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n" + header_tail;
    auto put = [&](const void* p, std::size_t n) {
      std::string raw(static_cast<const char*>(p), n);
      if (big) std::reverse(raw.begin(), raw.end());
      b += raw;
    };
    const float xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    for (const auto& v : xyz) {
      for (float c : v) put(&c, 4);
      b += char(9);
    }
    b += char(4);
    for (std::int32_t i : {0, 1, 2, 3}) put(&i, 4);
    b += std::string("\x02\x07\x07", 3);
    return b;
  };
  WriteFileAtomic(dir / "little.ply", binary(false));
  WriteFileAtomic(dir / "big.ply", binary(true));
  for (const char* f : {"ascii.ply", "little.ply", "big.ply"}) {
    const auto m = LoadMesh(dir / f).mesh;
    ASSERT_EQ(m.vertices.size(), 4u) << f;
    ASSERT_EQ(m.faces.size(), 2u) << f << ": the quad is two triangles";
    EXPECT_NEAR(m.vertices[2].x(), 1.0, 1e-12) << f;
    EXPECT_NEAR(m.vertices[2].y(), 1.0, 1e-12) << f;
  }
  // Damaged: counts beyond the file, indices out of range, cut bodies.
  WriteFileAtomic(dir / "huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\n\x01\x02");
  WriteFileAtomic(dir / "index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n");
  std::string cut = binary(false);
  cut.resize(cut.size() - 12);
  WriteFileAtomic(dir / "cut.ply", cut);
  for (const char* f : {"huge.ply", "index.ply", "cut.ply"}) {
    try {
      LoadMesh(dir / f);
      ADD_FAILURE() << f << " loaded";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kBadInput) << f;
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
}

TEST(MeshIo, LimitsAreEnforced) {
  testing::TempDir dir;
  WriteMesh(dir / "m.ply", Asymmetric());
  MeshLoadOptions small_file;
  small_file.max_file_bytes = 10;
  ExpectInputError(dir / "m.ply", small_file, "max_file_bytes");
  MeshLoadOptions few_triangles;
  few_triangles.max_triangles = 3;
  ExpectInputError(dir / "m.ply", few_triangles, "max_triangles");
}

TEST(MeshIo, NonsenseOptionsAreUsageErrors) {
  MeshLoadOptions o;
  o.units = "furlong";
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUsage);
    EXPECT_NE(std::string(e.what()).find("furlong"), std::string::npos);
  }
  o.units = "auto";
  o.up_axis = "up";
  EXPECT_THROW(o.Check(), Error);
  o.up_axis = "+z";
  o.units = "-2";
  EXPECT_THROW(o.Check(), Error);
}

TEST(MeshIo, WritingIsAtomicAndRoundTrips) {
  testing::TempDir dir;
  for (const std::string ext : {".obj", ".ply", ".stl", ".off", ".glb", ".gltf", ".dae", ".fbx"}) {
    const fs::path file = dir / ("rt" + ext);
    WriteMesh(file, Asymmetric());
    const LoadedMesh m = LoadMesh(file);
    EXPECT_NEAR(SurfaceArea(m.mesh), SurfaceArea(Asymmetric()), 1e-6) << ext;
  }
  for (const auto& e : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "left behind: " << e.path();
  }
  EXPECT_THROW(WriteMesh(dir / "x.xyz", Asymmetric()), Error);
}

// Every real mesh of the shared data folder loads, with plausible sizes where the unit is known.
TEST(MeshIoRealData, EverySharedMeshLoads) {
  PF_REQUIRE_SHARED_DATA("models");
  int count = 0;
  for (const auto& e : fs::recursive_directory_iterator(shared_data / "models")) {
    if (!e.is_regular_file() || !IsMeshFileExtension(e.path().extension().string())) continue;
    const LoadedMesh m = LoadMesh(e.path());
    EXPECT_GT(m.mesh.num_faces(), 0u) << e.path();
    ++count;
  }
  EXPECT_GE(count, 60);
  // YCB is in metres: the mug is about 12 cm across.
  const LoadedMesh mug = LoadMesh(shared_data / "models/ycb/models/025_mug/textured.obj");
  const double d = BoundingBox(mug.mesh).size().norm();
  EXPECT_GT(d, 0.08);
  EXPECT_LT(d, 0.25);
  EXPECT_EQ(mug.mesh.num_faces(), 16384u) << "texture missing from the .mtl must not matter";
  // The COLLADA pot states its unit; the result must be a pot-sized thing in metres.
  const LoadedMesh pot = LoadMesh(shared_data / "models/wecook-kitchen-cad/objects/cooking_pot.dae");
  const double pd = BoundingBox(pot.mesh).size().norm();
  EXPECT_GT(pd, 0.05) << "cooking pot diagonal " << pd;
  EXPECT_LT(pd, 2.0) << "cooking pot diagonal " << pd;
}

}  // namespace
}  // namespace protofind
