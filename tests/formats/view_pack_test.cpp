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
  // Damage all over the file, at every 5th byte: one byte flipped, and four bytes overwritten with
  // 0xff (a pack of the 1.0-era HDF5 format crashed inside HDF5 on that: a chunk index without a
  // checksum). Each must be refused, or (where it hit unused space) read back exactly the pack
  // that was written; never a crash, never silently different data.
  const ViewPack original = SamplePack();
  int refused = 0, same = 0;
  for (std::size_t at = 0; at < bytes.size(); at += 5) {
    for (int kind = 0; kind < 2; ++kind) {
      std::string bad = bytes;
      if (kind == 0) {
        bad[at] = char(bad[at] ^ 0x5a);
      } else {
        for (std::size_t j = at; j < std::min(bad.size(), at + 4); ++j) bad[j] = char(0xff);
      }
      WriteFileAtomic(dir / "damaged.h5", bad);
      try {
        const ViewPack q = ReadViewPack(dir / "damaged.h5");
        ASSERT_EQ(q.models.size(), 2u) << "damage " << kind << " at " << at;
        EXPECT_EQ(q.build_options_json, original.build_options_json) << "damage " << kind << " at " << at;
        for (std::size_t mi = 0; mi < 2; ++mi) {
          EXPECT_EQ(q.models[mi].name, original.models[mi].name) << "damage " << kind << " at " << at;
          EXPECT_EQ(q.models[mi].label, original.models[mi].label) << "damage " << kind << " at " << at;
          for (std::size_t l = 0; l < 2; ++l) {
            EXPECT_EQ(q.models[mi].levels[l].features, original.models[mi].levels[l].features) << "damage " << kind << " at " << at;
            EXPECT_EQ(q.models[mi].levels[l].camera_from_object, original.models[mi].levels[l].camera_from_object) << "damage " << kind << " at " << at;
            EXPECT_EQ(q.models[mi].levels[l].parent, original.models[mi].levels[l].parent) << "damage " << kind << " at " << at;
          }
        }
        ++same;
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ExitCode::kBadInput) << e.what();
        ++refused;
      }
    }
  }
  EXPECT_GT(refused, 8 * same) << "nearly every byte of a pack is covered by a checksum";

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

TEST(ViewPack, TellsWhetherItsMetadataHasChecksums) {
  testing::TempDir dir;
  WriteViewPack(dir / "new.h5", SamplePack());
  EXPECT_TRUE(ReadViewPack(dir / "new.h5").metadata_checksums);
  // The same pack in HDF5's 1.0-era formats, as protofind wrote packs before: its models group
  // copied into a file made with the library's default format bounds, the root's attributes
  // copied one by one. It reads the same, and says it has no metadata checksums.
  {
    const hid_t src = H5Fopen((dir / "new.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t dst = H5Fcreate((dir / "old.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(src, 0);
    ASSERT_GE(dst, 0);
    ASSERT_GE(H5Ocopy(src, "models", dst, "models", H5P_DEFAULT, H5P_DEFAULT), 0);
    auto copy_attribute = [](hid_t loc, const char* name, const H5A_info_t*, void* to) -> herr_t {
      const hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
      const hid_t type = H5Aget_type(a), space = H5Aget_space(a);
      std::vector<char> value(H5Aget_storage_size(a));
      H5Aread(a, type, value.data());
      const hid_t b = H5Acreate2(*static_cast<hid_t*>(to), name, type, space, H5P_DEFAULT, H5P_DEFAULT);
      const herr_t written = H5Awrite(b, type, value.data());
      H5Aclose(b);
      H5Sclose(space);
      H5Tclose(type);
      H5Aclose(a);
      return written;
    };
    hid_t to = dst;
    ASSERT_GE(H5Aiterate2(src, H5_INDEX_NAME, H5_ITER_INC, nullptr, copy_attribute, &to), 0);
    H5Fclose(dst);
    H5Fclose(src);
  }
  const ViewPack old = ReadViewPack(dir / "old.h5");
  EXPECT_FALSE(old.metadata_checksums);
  const ViewPack original = SamplePack();
  ASSERT_EQ(old.models.size(), original.models.size());
  EXPECT_EQ(old.build_options_json, original.build_options_json);
  EXPECT_EQ(old.models[1].name, original.models[1].name);
  EXPECT_EQ(old.models[1].levels[0].features, original.models[1].levels[0].features);
}

}  // namespace
}  // namespace protofind
