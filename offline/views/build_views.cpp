#include "offline/views/build_views.h"

#include <tbb/parallel_for.h>

#include <cereal/archives/json.hpp>
#include <cereal/types/string.hpp>
#include <chrono>
#include <csignal>
#include <cstring>
#include <map>
#include <optional>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/progress.h"
#include "common/stop_signals.h"
#include "common/threading.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "formats/pose_range_io.h"
#include "formats/view_pack.h"
#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"
#include "offline/views/debug_views.h"

namespace fs = std::filesystem;

namespace protofind {

Shard Shard::Parse(const std::string& text) {
  Shard s;
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    s.index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    s.count = std::stoi(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw UsageError("--shard: '" + text + "' is not i/N (for example 0/4)");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) throw UsageError("--shard: '" + text + "' needs 0 <= i < N");
  return s;
}

void BuildViewsOptions::Check() const {
  if (models.empty()) throw UsageError("--models: a model manifest or its folder is required");
  if (pose_range.empty()) throw UsageError("--pose-range: a pose range file is required");
  if (out.empty()) throw UsageError("--out: the pack to write is required");
  if (levels < 1 || levels > 8) throw UsageError("--levels: " + std::to_string(levels) + " is outside [1, 8]");
  if (finest_level < -1 || finest_level >= levels) throw UsageError("--finest-level: must be -1 (auto) or in [0, levels)");
  if (threads < 0) throw UsageError("--threads: must be >= 0");
  if (block_views < 1) throw UsageError("--block-views: must be >= 1");
  if (max_views_per_level < 1) throw UsageError("--max-views-per-level: must be >= 1");
  if (debug_views < 0) throw UsageError("--debug-views: must be >= 0");
  ViewSamplingOptions s = sampling;
  s.levels = levels;
  s.finest_level = std::max(0, finest_level);
  s.Check();
  edges.Check();
}

fs::path BuildViewsOptions::PartsDir() const {
  if (!parts_dir.empty()) return parts_dir;
  return fs::path(out.string() + ".parts");
}

std::string BuildViewsOptions::ContentJson() const {
  std::ostringstream os;
  {
    cereal::JSONOutputArchive ar(os, cereal::JSONOutputArchive::Options::Default());
    const int format_version = 1;
    ar(cereal::make_nvp("format_version", format_version), cereal::make_nvp("levels", levels),
       cereal::make_nvp("finest_level", finest_level), cereal::make_nvp("max_views_per_level", max_views_per_level),
       cereal::make_nvp("block_views", block_views), cereal::make_nvp("pixel_step", sampling.pixel_step),
       cereal::make_nvp("crease_deg", edges.crease_deg), cereal::make_nvp("sample_step_px", edges.sample_step_px),
       cereal::make_nvp("skip_facets", edges.skip_facets));
  }
  return os.str();
}

std::atomic<bool>& BuildStopRequested() { return StopRequested(); }

namespace {

constexpr char kUnitMagic[8] = {'P', 'F', 'U', 'N', 'I', 'T', '0', '1'};

// What the build is made of; every unit records its id so that a parts folder of other inputs is
// never mixed in.
std::string InputsId(const BuildViewsOptions& o, const std::string& manifest_sha, const std::string& pose_range_sha) {
  return Sha256Hex(o.ContentJson() + "\n" + manifest_sha + "\n" + pose_range_sha + "\n" + kVersion);
}

struct PlanModel {
  std::size_t index = 0;  // in the manifest
  std::string name, label, licence, source, sha256;
  fs::path file;
  double radius = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int finest_level = 0;
  std::vector<std::size_t> level_views;  // finest first
};

struct Unit {
  std::size_t id = 0;     // position in the plan; shard membership is id % count
  std::size_t model = 0;  // index into Plan::models
  int level_index = 0;    // 0: the model's finest stored level
  std::size_t first = 0, count = 0;
};

struct Plan {
  std::string inputs_id, manifest_sha256, pose_range_sha256;
  PoseRange range;
  std::vector<PlanModel> models;
  std::vector<Unit> units;
  std::size_t left_out = 0;
};

ViewSamplingOptions SamplingFor(const BuildViewsOptions& o, int finest) {
  ViewSamplingOptions s = o.sampling;
  s.levels = o.levels;
  s.finest_level = finest;
  return s;
}

// Lossless: doubles go through JSON unchanged (shortest round-trip form).
nlohmann::json RangeToPlanJson(const PoseRange& r) {
  return {{"longitude_rad", {r.longitude_min_rad, r.longitude_max_rad}},
          {"latitude_rad", {r.latitude_min_rad, r.latitude_max_rad}},
          {"roll_rad", {r.roll_min_rad, r.roll_max_rad}},
          {"distance_m", {r.distance_min_m, r.distance_max_m}},
          {"camera", {r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy, r.camera.width, r.camera.height}}};
}

PoseRange RangeFromPlanJson(const nlohmann::json& j) {
  PoseRange r;
  r.longitude_min_rad = j.at("longitude_rad").at(0);
  r.longitude_max_rad = j.at("longitude_rad").at(1);
  r.latitude_min_rad = j.at("latitude_rad").at(0);
  r.latitude_max_rad = j.at("latitude_rad").at(1);
  r.roll_min_rad = j.at("roll_rad").at(0);
  r.roll_max_rad = j.at("roll_rad").at(1);
  r.distance_min_m = j.at("distance_m").at(0);
  r.distance_max_m = j.at("distance_m").at(1);
  const auto& c = j.at("camera");
  r.camera = {c.at(0), c.at(1), c.at(2), c.at(3), c.at(4).get<int>(), c.at(5).get<int>()};
  return r;
}

nlohmann::json PlanToJson(const Plan& p, const BuildViewsOptions& o, const std::string& command_line) {
  nlohmann::json models = nlohmann::json::array();
  for (const auto& m : p.models) {
    models.push_back({{"index", m.index}, {"name", m.name}, {"label", m.label}, {"licence", m.licence}, {"source", m.source},
                      {"sha256", m.sha256}, {"file", m.file.string()}, {"radius_m", m.radius},
                      {"centre_m", {m.centre.x(), m.centre.y(), m.centre.z()}}, {"finest_level", m.finest_level},
                      {"level_views", m.level_views}});
  }
  return {{"format", "protofind-build-plan"},
          {"format_version", 1},
          {"inputs_id", p.inputs_id},
          {"tool_version", kVersion},
          {"command_line", command_line},
          {"build_options", nlohmann::json::parse(o.ContentJson())},
          {"pose_range", RangeToPlanJson(p.range)},
          {"pose_range_file_form", p.range.ToJson()},
          {"manifest", fs::absolute(o.models).lexically_normal().string()},
          {"manifest_sha256", p.manifest_sha256},
          {"pose_range_sha256", p.pose_range_sha256},
          {"units", p.units.size()},
          {"left_out", p.left_out},
          {"models", models}};
}

std::vector<Unit> UnitsOf(const PlanModel& m, std::size_t model, std::size_t block, std::size_t first_id) {
  std::vector<Unit> units;
  for (std::size_t l = 0; l < m.level_views.size(); ++l) {
    for (std::size_t first = 0; first < m.level_views[l]; first += block) {
      units.push_back({first_id + units.size(), model, int(l), first, std::min(block, m.level_views[l] - first)});
    }
  }
  return units;
}


// ---- unit files: little-endian, fixed header, a SHA-256 of everything before it at the end ----

struct UnitData {
  std::vector<std::uint32_t> counts;  // features per view
  std::vector<float> features;        // 6 per feature
};

fs::path UnitPath(const fs::path& parts, const Plan& plan, const Unit& u) {
  return parts / "units" / ("m" + std::to_string(plan.models[u.model].index) + "-l" + std::to_string(u.level_index) + "-v" +
                            std::to_string(u.first) + ".unit");
}

template <class T>
void Put(std::string* s, const T& v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

void WriteUnit(const fs::path& path, const std::string& inputs_id, const PlanModel& m, const Unit& u, const UnitData& d) {
  std::string s(kUnitMagic, sizeof(kUnitMagic));
  s += inputs_id;
  s += m.sha256;
  for (std::uint64_t v : {std::uint64_t(m.index), std::uint64_t(u.level_index), std::uint64_t(u.first), std::uint64_t(u.count),
                          std::uint64_t(d.features.size() / 6)}) {
    Put(&s, v);
  }
  s.append(reinterpret_cast<const char*>(d.counts.data()), d.counts.size() * sizeof(std::uint32_t));
  s.append(reinterpret_cast<const char*>(d.features.data()), d.features.size() * sizeof(float));
  s += Sha256Hex(s);
  WriteFileAtomic(path, s);
}

// The unit's data, or nothing with the reason when the file is absent, damaged or of other inputs.
std::optional<UnitData> ReadUnit(const fs::path& path, const std::string& inputs_id, const PlanModel& m, const Unit& u,
                                 std::string* why) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    *why = "missing";
    return std::nullopt;
  }
  const std::string s = ReadFileBytes(path);
  const std::size_t header = sizeof(kUnitMagic) + 128 + 5 * sizeof(std::uint64_t);
  if (s.size() < header + 64 || std::memcmp(s.data(), kUnitMagic, sizeof(kUnitMagic)) != 0) {
    *why = "not a unit file (truncated?)";
    return std::nullopt;
  }
  if (s.compare(8, 64, inputs_id) != 0) {
    *why = "built from other inputs or options";
    return std::nullopt;
  }
  if (s.compare(72, 64, m.sha256) != 0) {
    *why = "built from another version of the model file";
    return std::nullopt;
  }
  std::uint64_t f[5];
  std::memcpy(f, s.data() + 136, sizeof(f));
  if (f[0] != m.index || f[1] != std::uint64_t(u.level_index) || f[2] != u.first || f[3] != u.count) {
    *why = "holds another unit";
    return std::nullopt;
  }
  // Sizes are checked against the file before anything is allocated.
  if (f[4] > (s.size() / 24) || s.size() != header + 4 * f[3] + 24 * f[4] + 64) {
    *why = "has the wrong size (truncated or damaged)";
    return std::nullopt;
  }
  if (s.compare(s.size() - 64, 64, Sha256Hex(std::string_view(s).substr(0, s.size() - 64))) != 0) {
    *why = "checksum does not match (damaged)";
    return std::nullopt;
  }
  UnitData d;
  d.counts.resize(f[3]);
  d.features.resize(6 * f[4]);
  std::memcpy(d.counts.data(), s.data() + header, 4 * f[3]);
  std::memcpy(d.features.data(), s.data() + header + 4 * f[3], 24 * f[4]);
  std::uint64_t total = 0;
  for (auto c : d.counts) total += c;
  if (total != f[4]) {
    *why = "view counts do not add up";
    return std::nullopt;
  }
  return d;
}

// ---- planning and rendering ----

struct LoadedModel {
  PlanModel plan;
  Mesh centred;  // centred on its box, as the views see it
};

// InputError / UsageError text when the model cannot be built, else the plan entry.
std::optional<LoadedModel> PlanModelOf(const nlohmann::json& entry, std::size_t index, const fs::path& root, const nlohmann::json& manifest,
                                       const PoseRange& range, const BuildViewsOptions& o) {
  const fs::path file = root / entry.value("file", std::string());
  const std::string name = entry.value("name", entry.value("uid", file.filename().string()));
  LoadedModel lm;
  try {
    lm.centred = LoadMesh(file, ManifestLoadOptions(entry)).mesh;
  } catch (const Error& e) {
    PF_LOG_WARN("{}: left out: {}", name, e.what());
    return std::nullopt;
  }
  PlanModel& m = lm.plan;
  m.index = index;
  m.name = name;
  m.label = entry.value("label", manifest.value("label", std::string()));
  m.licence = entry.value("licence", std::string("unknown"));
  m.source = entry.value("source_url", file.string());
  m.file = fs::absolute(file).lexically_normal();
  m.sha256 = Sha256File(file);
  m.centre = BoundingBox(lm.centred).center();
  for (auto& v : lm.centred.vertices) {
    v -= m.centre;
    m.radius = std::max(m.radius, v.norm());
  }
  // A model larger than the nearest camera distance, or needing far more views than allowed, is
  // almost always a unit mistake (a millimetre file read as metres): say so and go on.
  if (m.radius >= 0.9 * range.distance_min_m) {
    PF_LOG_WARN("{}: left out: its radius {:.3f} m does not fit the pose range (nearest camera at {:.3f} m); wrong units?", name, m.radius,
                range.distance_min_m);
    return std::nullopt;
  }
  const ViewSamplingOptions s = SamplingFor(o, 0);
  std::vector<std::size_t> counts;  // views per level
  for (int l = 0; l < o.levels; ++l) counts.push_back(CountViews(range, m.radius, s, l));
  int finest = o.finest_level;
  if (finest < 0) {
    // The finest level within the budget; when none is, the coarsest level alone, unless even
    // that is far beyond it (then the model is almost surely in the wrong unit).
    finest = o.levels - 1;
    for (int l = 0; l < o.levels; ++l) {
      if (counts[std::size_t(l)] <= o.max_views_per_level) {
        finest = l;
        break;
      }
    }
  }
  const std::size_t views = counts[std::size_t(finest)];
  const std::size_t limit = o.finest_level < 0 ? 10 * o.max_views_per_level : o.max_views_per_level;
  if (views > limit) {
    PF_LOG_WARN("{}: left out: level {} would need {} views (limit {} from --max-views-per-level); wrong units, or raise --levels / "
                "--pixel-step",
                name, finest, views, limit);
    return std::nullopt;
  }
  if (views > o.max_views_per_level) {
    PF_LOG_WARN("{}: level {} needs {} views, over --max-views-per-level {}; building it anyway (raise --levels for fewer)", name, finest,
                views, o.max_views_per_level);
  }
  m.finest_level = finest;
  m.level_views.assign(counts.begin() + finest, counts.end());
  return lm;
}

UnitData RenderUnit(const EdgeViewRenderer& renderer, const std::vector<ViewLevel>& levels, const PlanModel& m, const Unit& u,
                    const PoseRange& range, Progress* progress) {
  const ViewLevel& lv = levels[std::size_t(u.level_index)];
  const CameraIntrinsics cam = range.camera.AtLevel(lv.level);
  std::vector<std::vector<EdgeFeature>> views(u.count);
  tbb::parallel_for(std::size_t(0), u.count, [&](std::size_t i) {
    if (BuildStopRequested().load()) return;
    views[i] = renderer.Render(lv.views[u.first + i].camera_from_object(), cam);
    progress->Tick();
  });
  if (BuildStopRequested().load()) throw Error(ExitCode::kInterrupted, "stopped");
  UnitData d;
  for (const auto& features : views) {
    d.counts.push_back(std::uint32_t(features.size()));
    for (const auto& f : features) {
      // Points go back to the model's own frame (the file's), the frame the poses are in.
      d.features.insert(d.features.end(), {f.pixel.x(), f.pixel.y(), f.direction_rad, float(f.point_m.x() + m.centre.x()),
                                           float(f.point_m.y() + m.centre.y()), float(f.point_m.z() + m.centre.z())});
    }
  }
  return d;
}

// The pack from the plan and its finished units (all of them present and sound).
// `have`: units already in memory; the rest are read from `parts`.
ViewPack AssemblePack(const Plan& plan, const nlohmann::json& plan_json, const BuildViewsOptions& o, const fs::path& parts,
                      const std::map<std::size_t, UnitData>& have, BuildViewsSummary* summary) {
  ViewPack pack;
  pack.tool_version = kVersion;
  pack.pose_range_json = JsonText(plan.range.ToJson());
  nlohmann::json options = plan_json.at("build_options");
  // Not the command line: --threads and the like must not change the pack's bytes.
  options["manifest"] = plan_json.at("manifest");
  options["manifest_sha256"] = plan_json.at("manifest_sha256");
  options["pose_range_sha256"] = plan_json.at("pose_range_sha256");
  options["inputs_id"] = plan.inputs_id;
  pack.build_options_json = JsonText(options);
  std::size_t next_unit = 0;
  for (const PlanModel& m : plan.models) {
    const auto levels = SampleViews(plan.range, m.radius, SamplingFor(o, m.finest_level));
    Eigen::Isometry3d centred_from_model = Eigen::Isometry3d::Identity();
    centred_from_model.translation() = -m.centre;
    ViewPackModel pm;
    pm.name = m.name;
    pm.label = m.label;
    pm.licence = m.licence;
    pm.source = m.source;
    pm.sha256 = m.sha256;
    pm.radius_m = m.radius;
    for (std::size_t li = 0; li < levels.size(); ++li) {
      const ViewLevel& lv = levels[li];
      ViewPackLevel out;
      out.level = lv.level;
      out.feature_offsets.push_back(0);
      for (std::size_t v = 0; v < lv.views.size(); ++v) {
        const ViewPose& p = lv.views[v];
        out.view_params.insert(out.view_params.end(), {p.longitude_rad, p.latitude_rad, p.distance_m});
        const Eigen::Matrix4d t = (p.camera_from_object() * centred_from_model).matrix();
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) out.camera_from_object.push_back(t(r, c));
        out.parent.push_back(lv.parent[v]);
      }
      for (std::size_t first = 0; first < lv.views.size(); first += o.block_views) {
        const Unit& u = plan.units.at(next_unit++);
        if (u.model != std::size_t(&m - plan.models.data()) || u.level_index != int(li) || u.first != first) {
          throw Error(ExitCode::kInternal, "build plan units are out of order");
        }
        std::optional<UnitData> read;
        const UnitData* data = nullptr;
        if (auto it = have.find(u.id); it != have.end()) {
          data = &it->second;
        } else {
          std::string why;
          read = ReadUnit(UnitPath(parts, plan, u), plan.inputs_id, m, u, &why);
          if (!read) throw InputError(UnitPath(parts, plan, u).string() + ": " + why);
          data = &*read;
        }
        std::size_t at = 0;
        for (auto c : data->counts) {
          out.features.insert(out.features.end(), data->features.begin() + std::ptrdiff_t(6 * at),
                              data->features.begin() + std::ptrdiff_t(6 * (at + c)));
          at += c;
          out.feature_offsets.push_back(out.features.size() / 6);
        }
      }
      summary->views += out.views();
      summary->features += out.features.size() / 6;
      pm.levels.push_back(std::move(out));
    }
    pack.models.push_back(std::move(pm));
    summary->models++;
  }
  return pack;
}

Plan PlanFromJson(const nlohmann::json& j) {
  Plan p;
  p.inputs_id = j.at("inputs_id");
  p.range = RangeFromPlanJson(j.at("pose_range"));
  p.left_out = j.at("left_out");
  for (const auto& e : j.at("models")) {
    PlanModel m;
    m.index = e.at("index");
    m.name = e.at("name");
    m.label = e.at("label");
    m.licence = e.at("licence");
    m.source = e.at("source");
    m.sha256 = e.at("sha256");
    m.file = e.at("file").get<std::string>();
    m.radius = e.at("radius_m");
    m.centre = Eigen::Vector3d(e.at("centre_m").at(0).get<double>(), e.at("centre_m").at(1).get<double>(), e.at("centre_m").at(2).get<double>());
    m.finest_level = e.at("finest_level");
    m.level_views = e.at("level_views").get<std::vector<std::size_t>>();
    p.models.push_back(std::move(m));
  }
  return p;
}

BuildViewsOptions OptionsFromPlanJson(const nlohmann::json& j) {
  BuildViewsOptions o;
  const auto& b = j.at("build_options");
  o.levels = b.at("levels");
  o.finest_level = b.at("finest_level");
  o.max_views_per_level = b.at("max_views_per_level");
  o.block_views = b.at("block_views");
  o.sampling.pixel_step = b.at("pixel_step");
  o.edges.crease_deg = b.at("crease_deg");
  o.edges.sample_step_px = b.at("sample_step_px");
  o.edges.skip_facets = b.value("skip_facets", true);
  return o;
}

void AddUnits(Plan* plan, std::size_t block) {
  plan->units.clear();
  for (std::size_t i = 0; i < plan->models.size(); ++i) {
    const auto u = UnitsOf(plan->models[i], i, block, plan->units.size());
    plan->units.insert(plan->units.end(), u.begin(), u.end());
  }
}

}  // namespace

BuildViewsSummary BuildViews(const BuildViewsOptions& options, const std::string& command_line) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const auto limit = LimitThreads(options.threads);
  BuildStopRequested().store(false);
  const StopSignals signals;
  fs::path manifest_path = options.models;
  if (fs::is_directory(manifest_path)) manifest_path /= "manifest.json";
  const nlohmann::json manifest = ReadModelManifest(manifest_path);
  Plan plan;
  plan.range = ReadPoseRange(options.pose_range);
  plan.manifest_sha256 = Sha256File(manifest_path);
  plan.pose_range_sha256 = Sha256File(options.pose_range);
  plan.inputs_id = InputsId(options, plan.manifest_sha256, plan.pose_range_sha256);
  const fs::path parts = options.PartsDir();
  const fs::path plan_path = parts / "plan.json";
  if (fs::exists(plan_path)) {
    const nlohmann::json old = ReadJsonFile(plan_path, "protofind-build-plan", 1);
    if (old.value("inputs_id", "") != plan.inputs_id) {
      throw UsageError(parts.string() + ": holds a build of other inputs or options; remove it or choose another --parts-dir");
    }
  }
  EnsureDirectory(parts / "units");

  BuildViewsSummary summary;
  const fs::path root = manifest_path.parent_path();
  std::size_t index = 0;
  std::size_t total_views = 0;
  std::vector<std::optional<LoadedModel>> loaded;
  for (const auto& entry : manifest.at("models")) {
    loaded.push_back(PlanModelOf(entry, index++, root, manifest, plan.range, options));
    if (!loaded.back()) {
      plan.left_out++;
      continue;
    }
    plan.models.push_back(loaded.back()->plan);
  }
  AddUnits(&plan, options.block_views);
  const Shard shard = options.sharded ? options.shard : Shard{};
  for (const Unit& u : plan.units) {
    if (int(u.id % std::size_t(shard.count)) == shard.index) {
      summary.units++;
      total_views += u.count;
    }
  }
  const nlohmann::json plan_json = PlanToJson(plan, options, command_line);
  WriteFileAtomic(plan_path, JsonText(plan_json, 1) + "\n");

  Progress progress("build-views", total_views);
  std::size_t model_slot = 0;
  // An unsharded build keeps its units for the pack instead of reading them back.
  std::map<std::size_t, UnitData> kept;
  for (auto& lm : loaded) {
    if (!lm) continue;
    const std::size_t mi = model_slot++;
    const PlanModel& m = plan.models[mi];
    std::vector<const Unit*> todo;
    for (const Unit& u : plan.units) {
      if (u.model != mi || int(u.id % std::size_t(shard.count)) != shard.index) continue;
      std::string why;
      if (auto done = ReadUnit(UnitPath(parts, plan, u), plan.inputs_id, m, u, &why)) {
        progress.Tick(u.count);
        if (!options.sharded) kept.emplace(u.id, std::move(*done));
        continue;
      }
      if (why != "missing") PF_LOG_WARN("{}: {}; rendering it again", UnitPath(parts, plan, u).string(), why);
      todo.push_back(&u);
    }
    if (todo.empty()) {
      lm.reset();
      continue;
    }
    const EdgeViewRenderer renderer(lm->centred, options.edges);
    if (renderer.crease_deg() != options.edges.crease_deg) {
      PF_LOG_INFO("{}: its faces bend at the facets of a curved surface; creases from {:.0f} deg for it instead of {:.0f} (--keep-facets keeps those)", m.name,
                  renderer.crease_deg(), options.edges.crease_deg);
    }
    const auto levels = SampleViews(plan.range, m.radius, SamplingFor(options, m.finest_level));
    for (const Unit* u : todo) {
      UnitData d;
      try {
        d = RenderUnit(renderer, levels, m, *u, plan.range, &progress);
      } catch (const Error& e) {
        if (e.code() != ExitCode::kInterrupted) throw;
        progress.Finish();
        throw Error(ExitCode::kInterrupted, "build-views: stopped by a signal; " + std::to_string(summary.units_rendered) +
                                                " units finished in this run are kept in " + parts.string() +
                                                "; run the same command again to resume");
      }
      WriteUnit(UnitPath(parts, plan, *u), plan.inputs_id, m, *u, d);
      if (!options.sharded) kept.emplace(u->id, std::move(d));
      summary.units_rendered++;
    }
    if (!options.debug_dir.empty() && !options.sharded) {
      WriteDebugViews(options.debug_dir, m.name, renderer, levels.front(), plan.range.camera.AtLevel(levels.front().level),
                      plan.range.camera, options.debug_views);
    }
    lm.reset();  // the mesh is no longer needed
  }
  progress.Finish();
  summary.left_out = plan.left_out;
  if (options.sharded) {
    // A marker that this shard's units are all there, for the merge step and for people.
    WriteFileAtomic(parts / ("shard-" + std::to_string(shard.index) + "-of-" + std::to_string(shard.count) + ".done"),
                    std::to_string(summary.units) + " units\n");
    summary.models = plan.models.size();
  } else {
    if (plan.models.empty()) throw Error(ExitCode::kNothingFound, manifest_path.string() + ": no model could be built");
    WriteViewPack(options.out, AssemblePack(plan, plan_json, options, parts, kept, &summary));
    std::error_code ec;
    fs::remove_all(parts, ec);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

BuildViewsSummary MergePacks(const fs::path& parts, const fs::path& out) {
  const auto start = std::chrono::steady_clock::now();
  const nlohmann::json plan_json = ReadJsonFile(parts / "plan.json", "protofind-build-plan", 1);
  Plan plan;
  BuildViewsOptions options;
  try {
    plan = PlanFromJson(plan_json);
    options = OptionsFromPlanJson(plan_json);
  } catch (const nlohmann::json::exception& e) {
    throw InputError((parts / "plan.json").string() + ": damaged build plan (" + e.what() + ")");
  }
  AddUnits(&plan, options.block_views);
  if (plan.units.size() != plan_json.at("units").get<std::size_t>()) throw InputError((parts / "plan.json").string() + ": unit count does not match");
  std::size_t missing = 0;
  std::string first_problem;
  for (const Unit& u : plan.units) {
    std::string why;
    if (!ReadUnit(UnitPath(parts, plan, u), plan.inputs_id, plan.models[u.model], u, &why)) {
      if (missing++ == 0) first_problem = UnitPath(parts, plan, u).string() + ": " + why;
    }
  }
  if (missing > 0) {
    throw InputError(parts.string() + ": " + std::to_string(missing) + " of " + std::to_string(plan.units.size()) +
                     " units are not finished (first: " + first_problem + "); run the missing shards again");
  }
  if (plan.models.empty()) throw Error(ExitCode::kNothingFound, parts.string() + ": the plan holds no model");
  BuildViewsSummary summary;
  summary.units = plan.units.size();
  summary.left_out = plan.left_out;
  WriteViewPack(out, AssemblePack(plan, plan_json, options, parts, {}, &summary));
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::string DescribeViewPack(const fs::path& path) {
  const ViewPack pack = ReadViewPack(path);
  std::ostringstream os;
  const PoseRange range = PackPoseRange(pack, path.string());
  constexpr double kDeg = 180.0 / M_PI;
  os << "pack: " << path.string() << "\nformat: protofind-viewpack " << kViewPackFormatVersion << ", tool " << pack.tool_version << "\n"
     << "camera: " << range.camera.width << "x" << range.camera.height << ", fx " << range.camera.fx << ", fy " << range.camera.fy
     << "\npose range: longitude [" << range.longitude_min_rad * kDeg << ", " << range.longitude_max_rad * kDeg << "] deg, latitude ["
     << range.latitude_min_rad * kDeg << ", " << range.latitude_max_rad * kDeg << "] deg, roll [" << range.roll_min_rad * kDeg << ", "
     << range.roll_max_rad * kDeg << "] deg, distance [" << range.distance_min_m << ", " << range.distance_max_m << "] m\n"
     << "checksums: data" << (pack.metadata_checksums ? std::string(" and metadata") : std::string(" only: ") + kNoMetadataChecksums) << "\n";
  std::size_t views = 0, features = 0;
  os << "models: " << pack.models.size() << "\n";
  for (const auto& m : pack.models) {
    os << "  " << m.name << " (" << (m.label.empty() ? "no label" : m.label) << ", licence " << m.licence << ", radius "
       << m.radius_m * 1000 << " mm, sha256 " << m.sha256.substr(0, 12) << ")\n";
    for (const auto& l : m.levels) {
      const std::size_t f = l.features.size() / 6;
      os << "    level " << l.level << ": " << l.views() << " views, " << f << " features (" << (l.views() ? f / l.views() : 0)
         << " per view)\n";
      views += l.views();
      features += f;
    }
  }
  os << "total: " << views << " views, " << features << " features\n";
  return os.str();
}

std::string VerifyViewPack(const fs::path& path) {
  const std::string where = path.string();
  const ViewPack pack = ReadViewPack(path);
  const PoseRange range = PackPoseRange(pack, where);
  std::ostringstream report;
  for (const auto& m : pack.models) {
    const std::string mw = where + ": model '" + m.name + "'";
    for (const auto& l : m.levels) {
      const std::string lw = mw + " level " + std::to_string(l.level);
      const CameraIntrinsics cam = range.camera.AtLevel(l.level);
      for (std::size_t v = 0; v < l.views(); ++v) {
        Eigen::Matrix4d t;
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) t(r, c) = l.camera_from_object[16 * v + std::size_t(4 * r + c)];
        const Eigen::Matrix3d rot = t.topLeftCorner<3, 3>();
        if (!(rot * rot.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-9) || std::abs(rot.determinant() - 1) > 1e-9 ||
            t.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
          throw InputError(lw + ": view " + std::to_string(v) + " has a pose that is not a rigid transform");
        }
        if (std::abs(t.col(3).head<3>().norm() - l.view_params[3 * v + 2]) > m.radius_m + 1e-6) {
          throw InputError(lw + ": view " + std::to_string(v) + " pose disagrees with its distance");
        }
      }
      for (std::size_t i = 0; i < l.features.size(); i += 6) {
        const float x = l.features[i], y = l.features[i + 1], d = l.features[i + 2];
        if (!(x >= 0 && y >= 0 && x < cam.width && y < cam.height) || !(d >= 0 && d < float(M_PI) + 1e-6f)) {
          throw InputError(lw + ": feature " + std::to_string(i / 6) + " lies outside the level's image or has a bad direction");
        }
      }
    }
  }
  report << where << ": sound: " << pack.models.size() << " models; formats, shapes, checksums, poses, parents and features checked";
  if (!pack.metadata_checksums) report << "; " << kNoMetadataChecksums;
  report << "\n";
  return report.str();
}

}  // namespace protofind
