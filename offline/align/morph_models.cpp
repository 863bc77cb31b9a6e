#include "offline/align/morph_models.h"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <regex>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/threading.h"
#include "common/version.h"
#include "offline/render/thumbnail.h"
#include "offline/select/selection.h"
#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"

namespace fs = std::filesystem;

namespace protofind {

void AlignModelsOptions::Check() const {
  if (source.empty()) throw UsageError("--source: a mesh file is required");
  if (target.empty()) throw UsageError("--target: a mesh file is required");
  if (threads < 0) throw UsageError("--threads: must be >= 0");
  source_load.Check();
  target_load.Check();
  align.Check();
}

nlohmann::json AlignModels(const AlignModelsOptions& options, const std::string& command_line) {
  options.Check();
  const auto limit = LimitThreads(options.threads);
  const LoadedMesh source = LoadMesh(options.source, options.source_load);
  const LoadedMesh target = LoadMesh(options.target, options.target_load);
  const auto start = std::chrono::steady_clock::now();
  const AlignmentResult a = AlignMeshes(source.mesh, target.mesh, options.align);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json report = {{"format", "protofind-alignment"}, {"format_version", 1},
                           {"tool_version", kVersion}, {"command_line", command_line},
                           {"options", options.align.ToJson()},
                           {"source", {{"file", options.source.string()}, {"sha256", Sha256File(options.source)}, {"load", source.report.ToJson()}}},
                           {"target", {{"file", options.target.string()}, {"sha256", Sha256File(options.target)}, {"load", target.report.ToJson()}}},
                           {"result", a.ToJson()}, {"seconds", seconds}};
  if (!options.json.empty()) WriteFileAtomic(options.json, JsonText(report, 1));
  return report;
}

void MorphModelsOptions::Check() const {
  if (selection.empty()) throw UsageError("--selection: a selection.json is required");
  if (out.empty()) throw UsageError("--out: an output folder is required");
  if (format != "ply" && format != "obj") throw UsageError("--format: '" + format + "' is not ply or obj");
  static const std::regex kPairs(R"(^all$|^\d+-\d+(,\d+-\d+)*$)");
  if (!std::regex_match(pairs, kPairs)) {
    throw UsageError("--pairs: '" + pairs + "' is neither 'all' nor ranks like '1-5,2-7'");
  }
  if (threads < 0) throw UsageError("--threads: must be >= 0");
  align.Check();
  morph.Check();
}

namespace {

struct Model {
  nlohmann::json entry;  // from the selection
  LoadedMesh mesh;
};

void WritePicture(const fs::path& path, const std::vector<std::vector<std::pair<const Mesh*, std::string>>>& rows) {
  const int tile = 170, label = 22, margin = 6;
  std::size_t cols = 0;
  for (const auto& r : rows) cols = std::max(cols, r.size());
  cv::Mat sheet(int(rows.size()) * (tile + label + margin) + margin, int(cols) * (tile + margin) + margin, CV_8UC3,
                cv::Scalar(255, 255, 255));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    // One frame for the whole row, so that sizes compare.
    AxisBox box = BoundingBox(*rows[r].front().first);
    for (const auto& [m, name] : rows[r]) {
      const AxisBox b = BoundingBox(*m);
      box.min = box.min.cwiseMin(b.min);
      box.max = box.max.cwiseMax(b.max);
    }
    ThumbnailOptions o;
    o.size_px = tile;
    o.frame_center = box.center();
    o.frame_half_size_m = 0.5 * box.size().norm();
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const bool ends = c == 0 || c + 1 == rows[r].size();
      o.colour = ends ? cv::Scalar(190, 170, 140) : cv::Scalar(120, 190, 230);
      const cv::Mat t = RenderThumbnail(*rows[r][c].first, o);
      const int x = margin + int(c) * (tile + margin), y = margin + int(r) * (tile + label + margin);
      t.copyTo(sheet(cv::Rect(x, y, tile, tile)));
      cv::putText(sheet, rows[r][c].second.substr(0, 26), {x + 2, y + tile + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  WritePng(path, sheet);
}

}  // namespace

MorphModelsSummary MorphModels(const MorphModelsOptions& options, const std::string& command_line) {
  options.Check();
  const auto limit = LimitThreads(options.threads);
  const auto begin = std::chrono::steady_clock::now();
  const nlohmann::json sel = ReadSelection(options.selection);

  // The inliers, by rank; every one must load, since the user chose them.
  std::map<int, Model> inliers;
  for (const auto& m : sel["models"]) {
    if (!m.value("inlier", false)) continue;
    const int rank = m.value("rank", 0);
    const std::string file = m.value("file", "");
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
      throw InputError(options.selection.string() + ": model '" + m.value("name", m.value("uid", "?")) + "' (rank " +
                       std::to_string(rank) + ") names " + file + ", which does not exist");
    }
    inliers[rank] = {m, LoadMesh(file, ManifestLoadOptions(m))};
  }
  std::vector<std::pair<int, int>> pairs;
  if (options.pairs == "all") {
    for (auto a = inliers.begin(); a != inliers.end(); ++a)
      for (auto b = std::next(a); b != inliers.end(); ++b) pairs.emplace_back(a->first, b->first);
  } else {
    static const std::regex kPair(R"((\d+)-(\d+))");
    for (auto it = std::sregex_iterator(options.pairs.begin(), options.pairs.end(), kPair); it != std::sregex_iterator(); ++it) {
      const int a = std::stoi((*it)[1]), b = std::stoi((*it)[2]);
      for (int r : {a, b}) {
        if (!inliers.count(r)) throw UsageError("--pairs: rank " + std::to_string(r) + " is not an inlier of " + options.selection.string());
      }
      if (a == b) throw UsageError("--pairs: " + std::to_string(a) + "-" + std::to_string(b) + " morphs a model with itself");
      pairs.emplace_back(a, b);
    }
  }
  if (pairs.empty()) throw Error(ExitCode::kNothingFound, options.selection.string() + ": fewer than two inliers, nothing to morph");

  EnsureDirectory(options.out / "models");
  nlohmann::json models = nlohmann::json::array();
  for (const auto& [rank, m] : inliers) {
    nlohmann::json e = m.entry;
    e.erase("d2");
    e["role"] = "inlier";
    models.push_back(e);
  }
  std::vector<std::vector<std::pair<const Mesh*, std::string>>> picture_rows;
  std::vector<Mesh> keep_alive;  // meshes drawn in the picture
  keep_alive.reserve(pairs.size() * (options.morph.eps.size() + 1));
  MorphModelsSummary summary;
  for (const auto& [ra, rb] : pairs) {
    const Model& a = inliers.at(ra);
    const Model& b = inliers.at(rb);
    const AlignmentResult alignment = AlignMeshes(a.mesh.mesh, b.mesh.mesh, options.align);
    const auto morphs = MorphMeshes(a.mesh.mesh, b.mesh.mesh, alignment, options.morph);
    PF_LOG_INFO("{} -> {}: scale {:.3f}, mean distance {:.2f} mm, overlap {:.0f}%", a.entry.value("name", "?"),
                b.entry.value("name", "?"), alignment.scale, 1000 * alignment.mean_distance_m, 100 * alignment.overlap);
    const bool draw = picture_rows.size() < 4 && !options.picture.empty();
    std::vector<std::pair<const Mesh*, std::string>> row;
    if (draw) {
      Mesh aligned = a.mesh.mesh;
      TransformMesh(alignment.target_from_source(), &aligned);
      keep_alive.push_back(std::move(aligned));
      row.emplace_back(&keep_alive.back(), "source: " + a.entry.value("name", "?"));
    }
    for (const auto& m : morphs) {
      char tag[32];
      std::snprintf(tag, sizeof(tag), "e%03d", int(std::lround(m.eps * 100)));
      const std::string uid = "morph-" + std::to_string(ra) + "-" + std::to_string(rb) + "-" + tag;
      const std::string file = "models/" + uid + "." + options.format;
      WriteMesh(options.out / file, m.mesh);
      if (m.collapsed_faces > 0) PF_LOG_WARN("{}: {} faces collapsed", uid, m.collapsed_faces);
      models.push_back({{"uid", uid},
                        {"name", "morph of " + a.entry.value("name", "?") + " and " + b.entry.value("name", "?") + " (eps " + std::string(tag + 1) + "%)"},
                        {"file", file},
                        {"sha256", Sha256File(options.out / file)},
                        {"units", "m"},
                        {"up_axis", "+z"},
                        {"licence", "derived from: " + a.entry.value("licence", "unknown") + "; " + b.entry.value("licence", "unknown")},
                        {"faces", m.mesh.num_faces()},
                        {"role", "morph"},
                        {"morph", {{"source", {{"uid", a.entry["uid"]}, {"rank", ra}, {"sha256", a.entry.value("sha256", "")}}},
                                   {"destination", {{"uid", b.entry["uid"]}, {"rank", rb}, {"sha256", b.entry.value("sha256", "")}}},
                                   {"eps", m.eps},
                                   {"collapsed_faces", m.collapsed_faces},
                                   {"alignment", alignment.ToJson()}}}});
      summary.morphs++;
      if (draw) {
        keep_alive.push_back(m.mesh);
        row.emplace_back(&keep_alive.back(), "morph eps " + std::to_string(m.eps).substr(0, 4));
      }
    }
    if (draw) {
      row.emplace_back(&b.mesh.mesh, "destination: " + b.entry.value("name", "?"));
      picture_rows.push_back(row);
    }
    summary.pairs++;
  }
  nlohmann::json pair_list = nlohmann::json::array();
  for (const auto& [a, b] : pairs) pair_list.push_back({a, b});
  nlohmann::json manifest = {
      {"format", "protofind-models"},
      {"format_version", 1},
      {"tool", "protofind morph-models"},
      {"tool_version", kVersion},
      {"command_line", command_line},
      {"options", {{"selection", options.selection.string()}, {"pairs", options.pairs}, {"eps", options.morph.eps},
                   {"format", options.format}, {"align", options.align.ToJson()}}},
      {"selection", fs::absolute(options.selection).lexically_normal().string()},
      {"selection_sha256", Sha256File(options.selection)},
      {"query", sel.value("query", "")},
      {"label", sel.value("label", "")},
      {"pairs", pair_list},
      {"models", models}};
  summary.manifest = options.out / "manifest.json";
  WriteFileAtomic(summary.manifest, JsonText(manifest, 1));
  if (!options.picture.empty()) WritePicture(options.picture, picture_rows);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  return summary;
}

}  // namespace protofind
