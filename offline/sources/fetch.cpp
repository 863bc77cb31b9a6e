#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"

#include <chrono>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {

MeshLoadOptions RecordLoadOptions(const ModelRecord& record) {
  MeshLoadOptions o;
  if (!record.units.empty()) o.units = record.units;
  if (!record.up_axis.empty()) o.up_axis = record.up_axis;
  return o;
}

MeshLoadOptions ManifestLoadOptions(const nlohmann::json& entry) {
  MeshLoadOptions o;
  for (const auto& [key, field] : {std::pair{"units", &o.units}, std::pair{"up_axis", &o.up_axis}}) {
    if (entry.contains(key) && entry[key].is_string() && !entry[key].get<std::string>().empty()) *field = entry[key].get<std::string>();
  }
  return o;
}

void FetchOptions::Check() const {
  if (query.empty() || Tokenize(query).empty()) throw UsageError("--query: must name an object (got '" + query + "')");
  if (source.empty()) throw UsageError("--source: a model folder or an http(s) address is required");
  if (out.empty()) throw UsageError("--out: an output folder is required");
  if (count < 1 || count > 1000) throw UsageError("--count: " + std::to_string(count) + " is outside [1, 1000]");
}

// A name that is safe as a file name on any system.
static std::string SafeName(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out.push_back(std::isalnum(c) || c == '-' || c == '.' ? char(c) : '_');
  return out.substr(0, 60);
}

FetchSummary FetchModels(const FetchOptions& options, const std::string& command_line) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  LabelSet labels = LabelSet::Default();
  if (!options.labels.empty()) labels.Merge(LabelSet::FromFile(options.labels));
  const fs::path cache = options.no_cache ? fs::path() : (options.cache_dir.empty() ? DefaultCacheDir() : options.cache_dir);
  auto source = MakeModelSource(options.source, labels, cache);

  PF_LOG_INFO("searching {} for '{}'", source->Describe(), options.query);
  const auto results = source->Search(options.query, options.count);
  FetchSummary summary;
  summary.results = results.size();
  if (results.empty()) PF_LOG_WARN("'{}': the source found no models", options.query);

  EnsureDirectory(options.out / "models");
  nlohmann::json models = nlohmann::json::array();
  nlohmann::json rejected = nlohmann::json::array();
  for (std::size_t i = 0; i < results.size(); ++i) {
    const ModelRecord& r = results[i];
    std::string ext = fs::path(r.file_name).extension().string();
    const std::string file = "models/" + (i < 9 ? std::string("0") : "") + std::to_string(i + 1) + "_" +
                             SafeName(r.uid) + ext;
    nlohmann::json entry = r.ToJson();
    entry["rank"] = i + 1;
    entry["file"] = file;
    try {
      entry["sha256"] = source->Fetch(r, options.out / file);
      const LoadedMesh mesh = LoadMesh(options.out / file, RecordLoadOptions(r));
      entry["load"] = mesh.report.ToJson();
      entry["faces"] = mesh.mesh.num_faces();
      models.push_back(entry);
      ++summary.fetched;
      PF_LOG_INFO("{:2}. {} ({} faces, {})", i + 1, r.name, mesh.mesh.num_faces(), r.licence);
    } catch (const Error& e) {
      if (e.code() == ExitCode::kNetwork && summary.fetched == 0 && i == 0) throw;  // the service is down
      PF_LOG_WARN("{:2}. {}: left out: {}", i + 1, r.name, e.what());
      entry["error"] = e.what();
      rejected.push_back(entry);
      ++summary.rejected;
      std::error_code ec;
      fs::remove(options.out / file, ec);
    }
  }

  nlohmann::json manifest = {
      {"format", "protofind-models"},
      {"format_version", 1},
      {"tool", "protofind fetch-models"},
      {"tool_version", kVersion},
      {"command_line", command_line},
      {"options", {{"query", options.query}, {"source", options.source}, {"count", options.count},
                   {"labels", options.labels.string()}}},
      {"query", options.query},
      {"label", labels.Resolve(options.query)},
      {"source", source->Describe()},
      {"models", models},
      {"rejected", rejected}};
  summary.manifest = options.out / "manifest.json";
  WriteFileAtomic(summary.manifest, JsonText(manifest, 2));
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

nlohmann::json ReadModelManifest(const fs::path& path) {
  const nlohmann::json doc = ReadJsonFile(path, "protofind-models");
  if (!doc.contains("models") || !doc["models"].is_array()) {
    throw InputError(path.string() + ": manifest has no \"models\" list");
  }
  for (const auto& m : doc["models"]) {
    if (!m.is_object() || !m.contains("file") || !m["file"].is_string() || !m.contains("uid")) {
      throw InputError(path.string() + ": a model entry lacks \"uid\" or \"file\"");
    }
  }
  return doc;
}

}  // namespace protofind
