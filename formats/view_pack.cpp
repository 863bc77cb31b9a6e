#include "formats/view_pack.h"

#include <nlohmann/json.hpp>

#include "formats/pose_range_io.h"

#include <hdf5.h>

#include <algorithm>
#include <cstring>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"

namespace fs = std::filesystem;

namespace protofind {
namespace {

// Closes an HDF5 handle when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  operator hid_t() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its own error stacks unless told not to; we report errors ourselves.
void Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

void Check(herr_t status, const std::string& what) {
  if (status < 0) throw OutputError(what);
}

std::string LevelHash(const ViewPackLevel& l) {
  Sha256 h;
  h.Update(l.view_params.data(), l.view_params.size() * sizeof(double));
  h.Update(l.camera_from_object.data(), l.camera_from_object.size() * sizeof(double));
  h.Update(l.parent.data(), l.parent.size() * sizeof(std::int32_t));
  h.Update(l.feature_offsets.data(), l.feature_offsets.size() * sizeof(std::uint64_t));
  h.Update(l.features.data(), l.features.size() * sizeof(float));
  return h.HexDigest();
}

// ---- writing ---------------------------------------------------------------------------------

void WriteStringAttr(hid_t obj, const char* name, const std::string& value, const std::string& where) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, std::max<std::size_t>(1, value.size()));
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok()) throw OutputError(where + ": cannot write attribute " + name);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  Check(H5Awrite(attr, type, padded.data()), where + ": cannot write attribute " + name);
}

template <typename T>
void WriteScalarAttr(hid_t obj, const char* name, hid_t type, T value, const std::string& where) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok()) throw OutputError(where + ": cannot write attribute " + name);
  Check(H5Awrite(attr, type, &value), where + ": cannot write attribute " + name);
}

Handle CreateGroup(hid_t parent, const std::string& name, const std::string& where) {
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  H5Pset_obj_track_times(gcpl, 0);
  Handle g(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), H5Gclose);
  if (!g.ok()) throw OutputError(where + ": cannot create group " + name);
  return g;
}

void WriteDataset(hid_t group, const char* name, hid_t type, const std::vector<hsize_t>& dims, const void* data,
                  const std::string& where) {
  Handle space(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_obj_track_times(dcpl, 0);
  std::vector<hsize_t> chunk = dims;
  chunk[0] = std::clamp<hsize_t>(dims[0], 1, 4096);
  for (std::size_t i = 1; i < chunk.size(); ++i) chunk[i] = std::max<hsize_t>(1, chunk[i]);
  Check(H5Pset_chunk(dcpl, int(chunk.size()), chunk.data()), where + ": chunking " + name);
  Check(H5Pset_fletcher32(dcpl), where + ": checksum filter " + name);
  Check(H5Pset_shuffle(dcpl), where + ": shuffle filter " + name);
  Check(H5Pset_deflate(dcpl, 4), where + ": deflate filter " + name);
  Handle ds(H5Dcreate2(group, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw OutputError(where + ": cannot create dataset " + name);
  if (dims[0] > 0) Check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + ": cannot write dataset " + name);
}

void CheckConsistent(const ViewPack& pack) {
  for (const auto& m : pack.models) {
    for (const auto& l : m.levels) {
      const std::size_t n = l.parent.size();
      if (l.view_params.size() != 3 * n || l.camera_from_object.size() != 16 * n || l.feature_offsets.size() != n + 1 ||
          l.features.size() % 6 != 0 || l.feature_offsets.back() != l.features.size() / 6) {
        throw Error(ExitCode::kInternal, "view pack: level " + std::to_string(l.level) + " of '" + m.name + "' is inconsistent");
      }
    }
  }
}

// ---- reading ---------------------------------------------------------------------------------

std::string ReadStringAttr(hid_t obj, const char* name, const std::string& where) {
  if (H5Aexists(obj, name) <= 0) throw InputError(where + ": attribute '" + name + "' is missing");
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr), H5Tclose);
  if (!attr.ok() || !type.ok() || H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0) {
    throw InputError(where + ": attribute '" + name + "' is not a fixed-length string");
  }
  const std::size_t size = H5Tget_size(type);
  if (size > (64u << 20)) throw InputError(where + ": attribute '" + name + "' is implausibly large");
  std::string value(size, '\0');
  if (H5Aread(attr, type, value.data()) < 0) throw InputError(where + ": attribute '" + name + "' cannot be read");
  value.resize(std::strlen(value.c_str()));
  return value;
}

template <typename T>
T ReadScalarAttr(hid_t obj, const char* name, hid_t type, const std::string& where) {
  if (H5Aexists(obj, name) <= 0) throw InputError(where + ": attribute '" + name + "' is missing");
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Handle space(H5Aget_space(attr), H5Sclose);
  if (!attr.ok() || H5Sget_simple_extent_npoints(space) != 1) throw InputError(where + ": attribute '" + name + "' is not a single value");
  T value{};
  if (H5Aread(attr, type, &value) < 0) throw InputError(where + ": attribute '" + name + "' is not a number");
  return value;
}

// Reads a dataset after checking its rank and every dimension but the first against `tail`;
// returns the first dimension.
template <typename T>
hsize_t ReadDataset(hid_t group, const char* name, hid_t type, const std::vector<hsize_t>& tail, std::vector<T>* out,
                    const std::string& where, hsize_t max_rows) {
  if (H5Lexists(group, name, H5P_DEFAULT) <= 0) throw InputError(where + ": dataset '" + name + "' is missing");
  Handle ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw InputError(where + ": dataset '" + name + "' cannot be opened");
  Handle space(H5Dget_space(ds), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank != int(tail.size()) + 1) {
    throw InputError(where + ": dataset '" + name + "' has rank " + std::to_string(rank) + ", expected " + std::to_string(tail.size() + 1));
  }
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  hsize_t per_row = 1;
  for (std::size_t i = 0; i < tail.size(); ++i) {
    if (dims[i + 1] != tail[i]) {
      throw InputError(where + ": dataset '" + name + "' has dimension " + std::to_string(i + 1) + " = " + std::to_string(dims[i + 1]) +
                       ", expected " + std::to_string(tail[i]));
    }
    per_row *= tail[i];
  }
  if (dims[0] > max_rows) throw InputError(where + ": dataset '" + name + "' has " + std::to_string(dims[0]) + " rows, more than the pack can hold");
  out->assign(std::size_t(dims[0] * per_row), T{});
  if (dims[0] > 0 && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) < 0) {
    throw InputError(where + ": dataset '" + name + "' cannot be read (damaged: checksum or compression error)");
  }
  return dims[0];
}

}  // namespace

void WriteViewPack(const fs::path& path, const ViewPack& pack) {
  Quiet();
  CheckConsistent(pack);
  if (path.has_parent_path()) EnsureDirectory(path.parent_path());
  AtomicOutput out(path);
  const std::string where = path.string();
  {
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    H5Pset_obj_track_times(fcpl, 0);  // the root group's header without times: the same bytes for the same pack
    // HDF5 1.10's formats throughout: its superblock, object headers, group indexes and chunk
    // indexes carry checksums, so a damaged file is refused where it is read (the datasets' own
    // fletcher32 covers their data). With the 1.0-era defaults the metadata had none, and a pack
    // with four bytes overwritten in a chunk index made HDF5 itself copy out of bounds (found by
    // flipping bytes all over a small pack).
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    Check(H5Pset_libver_bounds(fapl, H5F_LIBVER_V110, H5F_LIBVER_V110), where + ": HDF5 format bounds");
    Handle file(H5Fcreate(out.temp_path().c_str(), H5F_ACC_TRUNC, fcpl, fapl), H5Fclose);
    if (!file.ok()) throw OutputError(where + ": cannot create the HDF5 file");
    WriteStringAttr(file, "format", "protofind-viewpack", where);
    WriteScalarAttr<std::int64_t>(file, "format_version", H5T_NATIVE_INT64, kViewPackFormatVersion, where);
    WriteScalarAttr<std::int64_t>(file, "min_reader_version", H5T_NATIVE_INT64, 1, where);
    WriteStringAttr(file, "length_unit", "m", where);
    WriteStringAttr(file, "tool_version", pack.tool_version, where);
    WriteStringAttr(file, "build_options", pack.build_options_json, where);
    WriteStringAttr(file, "pose_range", pack.pose_range_json, where);
    Handle models = CreateGroup(file, "models", where);
    WriteScalarAttr<std::int64_t>(models, "count", H5T_NATIVE_INT64, std::int64_t(pack.models.size()), where);
    for (std::size_t i = 0; i < pack.models.size(); ++i) {
      const ViewPackModel& m = pack.models[i];
      Handle g = CreateGroup(models, std::to_string(i), where);
      WriteStringAttr(g, "name", m.name, where);
      WriteStringAttr(g, "label", m.label, where);
      WriteStringAttr(g, "licence", m.licence, where);
      WriteStringAttr(g, "source", m.source, where);
      WriteStringAttr(g, "sha256", m.sha256, where);
      WriteScalarAttr<double>(g, "radius_m", H5T_NATIVE_DOUBLE, m.radius_m, where);
      WriteScalarAttr<std::int64_t>(g, "levels", H5T_NATIVE_INT64, std::int64_t(m.levels.size()), where);
      for (std::size_t li = 0; li < m.levels.size(); ++li) {
        const ViewPackLevel& l = m.levels[li];
        Handle lg = CreateGroup(g, "level_" + std::to_string(li), where);
        WriteScalarAttr<std::int64_t>(lg, "level", H5T_NATIVE_INT64, l.level, where);
        WriteStringAttr(lg, "content_sha256", LevelHash(l), where);
        const hsize_t n = l.views(), f = l.features.size() / 6;
        WriteDataset(lg, "view_params", H5T_NATIVE_DOUBLE, {n, 3}, l.view_params.data(), where);
        WriteDataset(lg, "camera_from_object", H5T_NATIVE_DOUBLE, {n, 4, 4}, l.camera_from_object.data(), where);
        WriteDataset(lg, "parent", H5T_NATIVE_INT32, {n}, l.parent.data(), where);
        WriteDataset(lg, "feature_offsets", H5T_NATIVE_UINT64, {n + 1}, l.feature_offsets.data(), where);
        WriteDataset(lg, "features", H5T_NATIVE_FLOAT, {f, 6}, l.features.data(), where);
      }
    }
    if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) throw OutputError(where + ": cannot flush the HDF5 file");
  }
  out.Commit();
}

ViewPack ReadViewPack(const fs::path& path) {
  Quiet();
  const std::string where = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(where + ": no such view pack");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(where + ": not an HDF5 file (or its header is damaged)");
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw InputError(where + ": cannot be opened as HDF5 (truncated or damaged)");
  H5F_info2_t info;
  if (H5Fget_info2(file, &info) < 0) throw InputError(where + ": cannot be read as HDF5 (damaged)");
  const bool metadata_checksums = info.super.version >= 2;  // superblock 2 and later: checksummed metadata throughout
  const std::string format = ReadStringAttr(file, "format", where);
  if (format != "protofind-viewpack") throw InputError(where + ": format is '" + format + "', not a protofind view pack");
  const auto version = ReadScalarAttr<std::int64_t>(file, "format_version", H5T_NATIVE_INT64, where);
  const auto min_reader = ReadScalarAttr<std::int64_t>(file, "min_reader_version", H5T_NATIVE_INT64, where);
  if (min_reader > kViewPackFormatVersion) {
    throw InputError(where + ": needs a reader of version " + std::to_string(min_reader) + " (this one reads " +
                     std::to_string(kViewPackFormatVersion) + "); update protofind");
  }
  if (version < 1) throw InputError(where + ": format_version " + std::to_string(version) + " is not a version");
  if (ReadStringAttr(file, "length_unit", where) != "m") throw InputError(where + ": length_unit is not metres");
  ViewPack pack;
  pack.metadata_checksums = metadata_checksums;
  pack.tool_version = ReadStringAttr(file, "tool_version", where);
  pack.build_options_json = ReadStringAttr(file, "build_options", where);
  pack.pose_range_json = ReadStringAttr(file, "pose_range", where);
  if (H5Lexists(file, "models", H5P_DEFAULT) <= 0) throw InputError(where + ": group 'models' is missing");
  Handle models(H5Gopen2(file, "models", H5P_DEFAULT), H5Gclose);
  if (!models.ok()) throw InputError(where + ": group 'models' cannot be opened");
  const auto count = ReadScalarAttr<std::int64_t>(models, "count", H5T_NATIVE_INT64, where + " models");
  if (count < 0 || count > 100000) throw InputError(where + ": models/count " + std::to_string(count) + " is implausible");
  for (std::int64_t i = 0; i < count; ++i) {
    const std::string mw = where + " models/" + std::to_string(i);
    if (H5Lexists(models, std::to_string(i).c_str(), H5P_DEFAULT) <= 0) throw InputError(mw + ": missing");
    Handle g(H5Gopen2(models, std::to_string(i).c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) throw InputError(mw + ": cannot be opened");
    ViewPackModel m;
    m.name = ReadStringAttr(g, "name", mw);
    m.label = ReadStringAttr(g, "label", mw);
    m.licence = ReadStringAttr(g, "licence", mw);
    m.source = ReadStringAttr(g, "source", mw);
    m.sha256 = ReadStringAttr(g, "sha256", mw);
    m.radius_m = ReadScalarAttr<double>(g, "radius_m", H5T_NATIVE_DOUBLE, mw);
    const auto levels = ReadScalarAttr<std::int64_t>(g, "levels", H5T_NATIVE_INT64, mw);
    if (levels < 0 || levels > 16) throw InputError(mw + ": levels " + std::to_string(levels) + " is implausible");
    for (std::int64_t li = 0; li < levels; ++li) {
      const std::string name = "level_" + std::to_string(li);
      const std::string lw = mw + "/" + name;
      if (H5Lexists(g, name.c_str(), H5P_DEFAULT) <= 0) throw InputError(lw + ": missing");
      Handle lg(H5Gopen2(g, name.c_str(), H5P_DEFAULT), H5Gclose);
      if (!lg.ok()) throw InputError(lw + ": cannot be opened");
      ViewPackLevel l;
      l.level = int(ReadScalarAttr<std::int64_t>(lg, "level", H5T_NATIVE_INT64, lw));
      const hsize_t kMax = hsize_t(1) << 32;
      const hsize_t n = ReadDataset(lg, "parent", H5T_NATIVE_INT32, {}, &l.parent, lw, kMax);
      ReadDataset(lg, "view_params", H5T_NATIVE_DOUBLE, {3}, &l.view_params, lw, n);
      ReadDataset(lg, "camera_from_object", H5T_NATIVE_DOUBLE, {4, 4}, &l.camera_from_object, lw, n);
      ReadDataset(lg, "feature_offsets", H5T_NATIVE_UINT64, {}, &l.feature_offsets, lw, n + 1);
      const hsize_t f = ReadDataset(lg, "features", H5T_NATIVE_FLOAT, {6}, &l.features, lw, kMax * 16);
      if (l.view_params.size() != 3 * n || l.camera_from_object.size() != 16 * n || l.feature_offsets.size() != n + 1) {
        throw InputError(lw + ": datasets disagree on the number of views (" + std::to_string(n) + ")");
      }
      for (std::size_t v = 0; v < n; ++v) {
        if (l.feature_offsets[v] > l.feature_offsets[v + 1]) throw InputError(lw + ": feature_offsets decrease at view " + std::to_string(v));
      }
      if (l.feature_offsets.front() != 0 || l.feature_offsets.back() != f) {
        throw InputError(lw + ": feature_offsets do not cover the " + std::to_string(f) + " features");
      }
      if (ReadStringAttr(lg, "content_sha256", lw) != LevelHash(l)) throw InputError(lw + ": content checksum does not match (damaged)");
      m.levels.push_back(std::move(l));
    }
    for (std::size_t li = 0; li < m.levels.size(); ++li) {
      const auto& l = m.levels[li];
      const std::int64_t coarser = li + 1 < m.levels.size() ? std::int64_t(m.levels[li + 1].views()) : 0;
      for (std::size_t v = 0; v < l.views(); ++v) {
        const std::int32_t p = l.parent[v];
        if (li + 1 < m.levels.size() ? (p < 0 || p >= coarser) : p != -1) {
          throw InputError(mw + "/level_" + std::to_string(li) + ": view " + std::to_string(v) + " has parent " + std::to_string(p) +
                           ", outside the next level");
        }
      }
    }
    pack.models.push_back(std::move(m));
  }
  return pack;
}

PoseRange PackPoseRange(const ViewPack& pack, const std::string& where) {
  const nlohmann::json doc = nlohmann::json::parse(pack.pose_range_json, nullptr, false);
  if (doc.is_discarded()) throw InputError(where + ": the pack's pose_range attribute is not JSON");
  return PoseRangeFromJson(doc, where + ": pose_range");
}

}  // namespace protofind
