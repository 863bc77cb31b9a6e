#include "offline/select/selection.h"

#include <tbb/parallel_for.h>

#include <chrono>
#include <limits>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/threading.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/render/contact_sheet.h"
#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"

namespace fs = std::filesystem;

namespace protofind {

void SelectionOptions::Check() const {
  d2.Check();
  ParseHistogramDistance(distance);
  if (k < 1 || k > 100) throw UsageError("--k: " + std::to_string(k) + " is outside [1, 100]");
  if (restarts < 1 || restarts > 10000) throw UsageError("--restarts: " + std::to_string(restarts) + " is outside [1, 10000]");
  if (!(grow >= 0.0 && grow <= 10.0)) throw UsageError("--grow: " + std::to_string(grow) + " is outside [0, 10]");
  if (!(grow_quantile >= 0.0 && grow_quantile <= 1.0)) throw UsageError("--grow-quantile: must be in [0, 1]");
  if (!(join_distance >= 0.0)) throw UsageError("--join-distance: must be >= 0");
}

nlohmann::json SelectionOptions::ToJson() const {
  // Flat, with the flags' names ('-' as '_'), so that a stored run can be repeated by hand.
  nlohmann::json j = d2.ToJson();
  j.update({{"distance", distance}, {"k", k}, {"restarts", restarts}, {"seed", seed}, {"grow", grow}, {"grow_quantile", grow_quantile}, {"join_distance", join_distance}});
  return j;
}

// Below this, distances between D2 histograms are sampling noise (two samplings of one mesh).
constexpr double kMinRadius = 2e-4;

SelectionResult SelectInliers(const std::vector<D2Histogram>& histograms, const SelectionOptions& options) {
  options.Check();
  const HistogramDistance dist = ParseHistogramDistance(options.distance);
  const std::size_t n = histograms.size();
  SelectionResult r;
  r.distance_matrix.assign(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      r.distance_matrix[i][j] = r.distance_matrix[j][i] = Distance(dist, histograms[i].pdf, histograms[j].pdf);
    }
  }
  if (n == 0) return r;
  std::vector<std::vector<double>> points;
  for (const auto& h : histograms) points.push_back(h.pdf);
  KMeansOptions km;
  km.k = options.k;
  km.restarts = options.restarts;
  km.seed = options.seed;
  km.distance = dist;
  const KMeansResult clusters = KMeans(points, km);
  r.cluster = clusters.assignment;
  r.cluster_sizes.assign(clusters.centres.size(), 0);
  r.distance_to_centre.resize(n);
  std::vector<double> spread(clusters.centres.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = std::size_t(r.cluster[i]);
    r.cluster_sizes[c]++;
    r.distance_to_centre[i] = Distance(dist, points[i], clusters.centres[c]);
    spread[c] += r.distance_to_centre[i];
  }
  // Largest, then tightest, then the one with the best ranked member (clusters are numbered by
  // their first member, so the lower number).
  int best = 0;
  for (int c = 1; c < int(clusters.centres.size()); ++c) {
    const auto cb = std::size_t(best), cc = std::size_t(c);
    if (r.cluster_sizes[cc] > r.cluster_sizes[cb] ||
        (r.cluster_sizes[cc] == r.cluster_sizes[cb] &&
         spread[cc] / r.cluster_sizes[cc] < spread[cb] / r.cluster_sizes[cb] - 1e-12)) {
      best = c;
    }
  }
  r.inlier_cluster = best;
  const auto& centre = clusters.centres[std::size_t(best)];
  r.inlier.resize(n);
  r.distance_to_inlier_centre.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.inlier[i] = r.cluster[i] == best;
    r.distance_to_inlier_centre[i] = Distance(dist, points[i], centre);
    if (r.inlier[i]) r.inlier_radius = std::max(r.inlier_radius, r.distance_to_inlier_centre[i]);
  }
  if (options.grow > 0.0 || options.join_distance > 0.0) {
    std::vector<double> d = r.distance_to_inlier_centre;
    const auto q = std::min(n - 1, static_cast<std::size_t>(std::floor(options.grow_quantile * double(n - 1))));
    std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(q), d.end());
    const double typical = d[q];
    const double threshold = std::max({r.inlier_radius, options.grow * std::max(typical, kMinRadius), options.join_distance});
    for (std::size_t i = 0; i < n; ++i) {
      if (r.distance_to_inlier_centre[i] <= threshold) r.inlier[i] = true;
    }
  }
  return r;
}

void SelectModelsOptions::Check() const {
  if (models.empty()) throw UsageError("--models: a model manifest or its folder is required");
  if (out.empty()) throw UsageError("--out: the selection file to write is required");
  if (threads < 0) throw UsageError("--threads: must be >= 0");
  selection.Check();
}

SelectModelsSummary SelectModels(const SelectModelsOptions& options, const std::string& command_line) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  fs::path manifest_path = options.models;
  if (fs::is_directory(manifest_path)) manifest_path /= "manifest.json";
  const nlohmann::json manifest = ReadModelManifest(manifest_path);
  const fs::path root = manifest_path.parent_path();
  const auto& models = manifest["models"];
  const std::size_t n = models.size();

  struct Item {
    LoadedMesh mesh;
    D2Histogram d2;
    std::string error;
  };
  std::vector<Item> items(n);
  const auto limit = LimitThreads(options.threads);
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    const auto& m = models[i];
    try {
      items[i].mesh = LoadMesh(root / m["file"].get<std::string>(), ManifestLoadOptions(m));
      items[i].d2 = ComputeD2(items[i].mesh.mesh, options.selection.d2);
    } catch (const Error& e) {
      items[i].error = e.what();
    }
  });

  std::vector<std::size_t> loaded;
  std::vector<D2Histogram> hists;
  nlohmann::json failed = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) {
    if (items[i].error.empty()) {
      loaded.push_back(i);
      hists.push_back(items[i].d2);
    } else {
      PF_LOG_WARN("{}: left out: {}", models[i].value("name", models[i]["uid"].get<std::string>()), items[i].error);
      failed.push_back({{"uid", models[i]["uid"]}, {"file", models[i]["file"]}, {"error", items[i].error}});
    }
  }
  if (loaded.empty()) throw Error(ExitCode::kNothingFound, manifest_path.string() + ": no model could be loaded");
  const SelectionResult sel = SelectInliers(hists, options.selection);

  nlohmann::json out_models = nlohmann::json::array();
  std::vector<SheetEntry> sheet;
  for (std::size_t k = 0; k < loaded.size(); ++k) {
    const auto& m = models[loaded[k]];
    const Item& it = items[loaded[k]];
    out_models.push_back({{"uid", m["uid"]},
                          {"name", m.value("name", "")},
                          {"rank", m.value("rank", int(loaded[k]) + 1)},
                          {"file", (fs::absolute(root) / m["file"].get<std::string>()).lexically_normal().string()},
                          {"sha256", m.value("sha256", "")},
                          {"licence", m.value("licence", "unknown")},
                          {"units", m.value("units", "")},
                          {"up_axis", m.value("up_axis", "")},
                          {"faces", it.mesh.mesh.num_faces()},
                          {"cluster", sel.cluster[k]},
                          {"distance_to_centre", sel.distance_to_centre[k]},
                          {"distance_to_inlier_centre", sel.distance_to_inlier_centre[k]},
                          {"inlier", bool(sel.inlier[k])},
                          {"mean_distance_m", it.d2.mean_distance_m},
                          {"mode_distance_m", it.d2.mode_distance_m},
                          {"d2", it.d2.pdf}});
    sheet.push_back({&it.mesh.mesh, m.value("name", m["uid"].get<std::string>()), sel.cluster[k], bool(sel.inlier[k]),
                     sel.distance_to_centre[k]});
  }
  SelectModelsSummary summary;
  summary.models = n;
  summary.loaded = loaded.size();
  summary.inliers = std::size_t(std::count(sel.inlier.begin(), sel.inlier.end(), true));

  nlohmann::json doc = {
      {"format", "protofind-selection"},
      {"format_version", 1},
      {"tool", "protofind select-models"},
      {"tool_version", kVersion},
      {"command_line", command_line},
      {"options", options.selection.ToJson()},
      {"manifest", fs::absolute(manifest_path).lexically_normal().string()},
      {"manifest_sha256", Sha256File(manifest_path)},
      {"query", manifest.value("query", "")},
      {"label", manifest.value("label", "")},
      {"inlier_cluster", sel.inlier_cluster},
      {"inlier_radius", sel.inlier_radius},
      {"cluster_sizes", sel.cluster_sizes},
      {"models", out_models},
      {"failed", failed},
      {"distance_matrix", sel.distance_matrix}};
  WriteFileAtomic(options.out, JsonText(doc, 1));
  if (!options.picture.empty()) {
    WriteContactSheet(options.picture, sheet, sel.inlier_cluster, "query: " + manifest.value("query", std::string("?")) + "   (" +
                                                  std::to_string(summary.inliers) + " of " + std::to_string(loaded.size()) +
                                                  " selected)");
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

nlohmann::json ReadSelection(const fs::path& path) {
  const nlohmann::json doc = ReadJsonFile(path, "protofind-selection");
  if (!doc.contains("models") || !doc["models"].is_array()) throw InputError(path.string() + ": no \"models\" list");
  return doc;
}

}  // namespace protofind
