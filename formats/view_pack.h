#pragma once
// View packs: the HDF5 files that carry a model's edge views from build-views to the robot.
//
//   /                      attributes format = "protofind-viewpack", format_version, min_reader_version,
//                          length_unit = "m", tool_version, build_options (JSON), pose_range (JSON)
//   /models/<i>            attributes name, label, licence, source, sha256 (of the model file), radius_m
//   /models/<i>/level_<k>  k-th stored level, finest first; attributes level (the pyramid level it
//                          serves: features are in pixels of an image 2^level times smaller),
//                          content_sha256; datasets
//       view_params        (n, 3) float64: longitude_rad, latitude_rad, distance_m
//       camera_from_object (n, 4, 4) float64
//       parent             (n) int32: view index on level l + 1, -1 on the coarsest level
//       feature_offsets    (n + 1) uint64: view v's features are rows [offsets[v], offsets[v + 1])
//       features           (m, 6) float32: x_px, y_px, direction_rad, x_m, y_m, z_m (object frame)
//
// Datasets are chunked, deflate-compressed and Fletcher-32 checked by HDF5; each level also
// carries the SHA-256 of its datasets' bytes. The file is written in HDF5 1.10's formats
// (superblock 3), whose metadata (object headers with the attributes, group and chunk indexes)
// is checksummed too. The reader checks the format and versions, the shapes of every dataset
// before it allocates, the offsets and parents, and the checksums, and turns a damaged or
// foreign file into an InputError naming the file and the part; it never crashes on one. Readable
// by h5dump and h5py (with HDF5 1.10 or later).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/camera.h"

namespace protofind {

inline constexpr int kViewPackFormatVersion = 1;

struct ViewPackLevel {
  int level = 0;
  std::vector<double> view_params;           // 3 per view
  std::vector<double> camera_from_object;    // 16 per view, row-major
  std::vector<std::int32_t> parent;          // 1 per view
  std::vector<std::uint64_t> feature_offsets;  // views + 1
  std::vector<float> features;               // 6 per feature
  std::size_t views() const { return parent.size(); }
};

struct ViewPackModel {
  std::string name, label, licence, source, sha256;
  double radius_m = 0;
  std::vector<ViewPackLevel> levels;
};

struct ViewPack {
  std::string tool_version;
  std::string build_options_json;
  std::string pose_range_json;
  std::vector<ViewPackModel> models;
  // Read: whether the file's HDF5 metadata (superblock, object headers with the attributes,
  // group and chunk indexes) carries checksums, as WriteViewPack writes it (HDF5 1.10 formats).
  // Packs written by protofind before 2026-12-18 have checksums on their datasets' data only:
  // damage to their metadata can go unnoticed (or crash HDF5); rebuilding them adds them. The
  // writer ignores it (it always writes them).
  bool metadata_checksums = true;
};

// What pack-info, verify and match-online say of a pack whose metadata has no checksums.
inline constexpr const char* kNoMetadataChecksums =
    "written before view packs had metadata checksums (damage to its HDF5 metadata can go unnoticed); rebuild it to have them";

// Writes through a temporary name; the bytes depend only on the pack (no timestamps).
// OutputError naming the path on failure; InternalError when the pack is inconsistent.
void WriteViewPack(const std::filesystem::path& path, const ViewPack& pack);
// InputError naming the file and what is wrong.
ViewPack ReadViewPack(const std::filesystem::path& path);
// The pose range (with the camera) the pack was built for; InputError naming `where`.
PoseRange PackPoseRange(const ViewPack& pack, const std::string& where);

}  // namespace protofind
