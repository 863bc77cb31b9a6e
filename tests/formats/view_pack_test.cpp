#include "formats/view_pack.h"

#include <hdf5.h>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/files.h"
#include "common/random.h"
#include "test_util.h"

#include <functional>

namespace protofind {
namespace {

namespace fs = std::filesystem;

ViewPack SamplePack() {
  Rng g(3);
  ViewPack p;
  p.tool_version = "test";
  p.build_options_json = R"({"levels": 2})";
  p.pose_range_json = R"({"distance_min_m": 0.5})";
  for (int mi = 0; mi < 2; ++mi) {
    ViewPackModel m;
    m.name = "model " + std::to_string(mi);
    m.label = "mug";
    m.licence = "CC BY 4.0";
    m.source = "generated";
    m.sha256 = std::string(64, 'a');
    m.radius_m = 0.06;
    const int sizes[2] = {7, 3};
    for (int l = 0; l < 2; ++l) {
      ViewPackLevel lv;
      lv.level = l;
      lv.feature_offsets.push_back(0);
      for (int v = 0; v < sizes[l]; ++v) {
        for (int k = 0; k < 3; ++k) lv.view_params.push_back(g.Uniform());
        for (int k = 0; k < 16; ++k) lv.camera_from_object.push_back(g.Uniform());
        lv.parent.push_back(l == 0 ? v % 3 : -1);
        const int features = int(g.Below(50));
        for (int f = 0; f < 6 * features; ++f) lv.features.push_back(float(g.Uniform()));
        lv.feature_offsets.push_back(lv.features.size() / 6);
      }
      m.levels.push_back(lv);
    }
    p.models.push_back(m);
  }
  return p;
}

void ExpectRejected(const fs::path& file, const std::string& needle) {
  try {
    ReadViewPack(file);
    FAIL() << "accepted a damaged pack (" << needle << ")";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  }
}

TEST(ViewPack, RoundTripsAndWritesTheSameBytes) {
  testing::TempDir dir;
  const ViewPack p = SamplePack();
  WriteViewPack(dir / "a.h5", p);
  WriteViewPack(dir / "b.h5", p);
  EXPECT_EQ(ReadFileBytes(dir / "a.h5"), ReadFileBytes(dir / "b.h5")) << "no timestamps in the file";
  const ViewPack q = ReadViewPack(dir / "a.h5");
  ASSERT_EQ(q.models.size(), 2u);
  EXPECT_EQ(q.build_options_json, p.build_options_json);
  EXPECT_EQ(q.models[1].name, "model 1");
  EXPECT_DOUBLE_EQ(q.models[0].radius_m, 0.06);
  for (int mi = 0; mi < 2; ++mi) {
    for (int l = 0; l < 2; ++l) {
      const auto& a = p.models[std::size_t(mi)].levels[std::size_t(l)];
      const auto& b = q.models[std::size_t(mi)].levels[std::size_t(l)];
      EXPECT_EQ(a.features, b.features);
      EXPECT_EQ(a.camera_from_object, b.camera_from_object);
      EXPECT_EQ(a.parent, b.parent);
      EXPECT_EQ(a.feature_offsets, b.feature_offsets);
    }
  }
  for (const auto& e : fs::directory_iterator(dir.path())) EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos);
}

TEST(ViewPack, DamagedAndForeignFilesGiveClearErrors) {
  testing::TempDir dir;
  WriteViewPack(dir / "good.h5", SamplePack());
  const std::string bytes = ReadFileBytes(dir / "good.h5");

  ExpectRejected(dir / "missing.h5", "no such view pack");
  WriteFileAtomic(dir / "text.h5", "hello, not HDF5");
  ExpectRejected(dir / "text.h5", "not an HDF5 file");
  WriteFileAtomic(dir / "truncated.h5", bytes.substr(0, bytes.size() / 2));
  ExpectRejected(dir / "truncated.h5", "truncated.h5");
  // Flipped bytes all over the file: each must be refused, or (where the flip hit unused space)
  // read back exactly the pack that was written; never a crash, never silently different data.
  const ViewPack original = SamplePack();
  int refused = 0;
  for (std::size_t at = bytes.size() / 8; at < bytes.size(); at += bytes.size() / 23) {
    std::string bad = bytes;
    bad[at] = char(bad[at] ^ 0x5a);
    WriteFileAtomic(dir / "flipped.h5", bad);
    try {
      const ViewPack q = ReadViewPack(dir / "flipped.h5");
      ASSERT_EQ(q.models.size(), 2u) << "flip at " << at;
      for (std::size_t mi = 0; mi < 2; ++mi) {
        EXPECT_EQ(q.models[mi].name, original.models[mi].name) << "flip at " << at;
        for (std::size_t l = 0; l < 2; ++l) {
          EXPECT_EQ(q.models[mi].levels[l].features, original.models[mi].levels[l].features) << "flip at " << at;
          EXPECT_EQ(q.models[mi].levels[l].camera_from_object, original.models[mi].levels[l].camera_from_object) << "flip at " << at;
        }
      }
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kBadInput) << e.what();
      ++refused;
    }
  }
  EXPECT_GE(refused, 3);

  // A newer format, a missing dataset, a foreign HDF5 file.
  auto edit = [&](const std::string& name, const std::function<void(hid_t)>& change) {
    WriteFileAtomic(dir / name, bytes);
    const hid_t f = H5Fopen((dir / name).c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    change(f);
    H5Fclose(f);
  };
  edit("newer.h5", [](hid_t f) {
    const std::int64_t v = 99;
    const hid_t a = H5Aopen(f, "min_reader_version", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  });
  ExpectRejected(dir / "newer.h5", "update protofind");
  edit("no_features.h5", [](hid_t f) { H5Ldelete(f, "models/1/level_0/features", H5P_DEFAULT); });
  ExpectRejected(dir / "no_features.h5", "'features' is missing");
  edit("foreign.h5", [](hid_t f) { H5Adelete(f, "format"); });
  ExpectRejected(dir / "foreign.h5", "attribute 'format' is missing");
}

}  // namespace
}  // namespace protofind
