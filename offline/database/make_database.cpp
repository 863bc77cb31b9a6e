#include "offline/database/make_database.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <map>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/progress.h"
#include "common/random.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/database/kitchen.h"
#include "offline/sources/labels.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {

void MakeDatabaseOptions::Check() const {
  if (out.empty()) throw UsageError("--out: an output folder is required");
  if (instances_per_class < 4 || instances_per_class > 500) {
    throw UsageError("--instances-per-class: " + std::to_string(instances_per_class) + " is outside [4, 500]");
  }
  if (outliers_per_kind < 0 || outliers_per_kind > 100) {
    throw UsageError("--outliers-per-kind: " + std::to_string(outliers_per_kind) + " is outside [0, 100]");
  }
}

namespace {

// What the search returns with each class: another meaning of its word, scenes holding it, and
// similar objects that uploaders tagged with it. Each entry: shape kind, the words it is tagged
// with, and a name template.
struct Outlier {
  std::string kind;
  std::string role;  // "other-meaning", "scene", "similar"
  std::vector<std::string> tags;
  std::string name;
};

const std::map<std::string, std::vector<Outlier>>& OutlierPlan() {
  static const std::map<std::string, std::vector<Outlier>> k = {
      {"mug", {{"bust", "other-meaning", {"mug", "face", "bust", "sculpture"}, "Mug shot bust"},
               {"table with mugs", "scene", {"mug", "table", "coffee mug", "breakfast"}, "Breakfast table with mugs"},
               {"cup", "similar", {"mug", "cup", "coffee"}, "Espresso mug"},
               {"glass", "similar", {"beer mug", "glass"}, "Beer mug glass"}}},
      {"cup", {{"trophy", "other-meaning", {"cup", "trophy", "award", "winner"}, "Trophy cup"},
               {"table with cups", "scene", {"cup", "tea cup", "table", "tea party"}, "Tea table with cups"},
               {"mug", "similar", {"cup", "mug"}, "Coffee cup big"},
               {"glass", "similar", {"cup", "glass cup"}, "Glass cup"}}},
      {"glass", {{"glass pane", "other-meaning", {"glass", "window", "pane"}, "Glass window pane"},
                 {"shelf with glasses", "scene", {"glass", "glasses", "bar", "shelf"}, "Bar shelf with glasses"},
                 {"cup", "similar", {"glass", "tea glass"}, "Tea glass"},
                 {"bottle", "similar", {"glass", "glass bottle"}, "Glass bottle"}}},
      {"bowl", {{"super bowl trophy", "other-meaning", {"bowl", "super bowl", "trophy"}, "Super Bowl trophy"},
                {"shelf with bowls", "scene", {"bowl", "shelf", "kitchen shelf"}, "Kitchen shelf with bowls"},
                {"plate", "similar", {"bowl", "deep plate"}, "Shallow bowl plate"},
                {"cooking pot", "similar", {"mixing bowl", "pot"}, "Steel mixing bowl"}}},
      {"plate", {{"licence plate", "other-meaning", {"plate", "license plate", "car"}, "License plate"},
                 {"shelf with plates", "scene", {"plate", "plates", "shelf", "dish rack"}, "Shelf with plates"},
                 {"bowl", "similar", {"plate", "deep plate"}, "Deep plate"},
                 {"frying pan", "similar", {"plate", "griddle plate"}, "Griddle plate"}}},
      {"cooking pot", {{"flower pot", "other-meaning", {"pot", "cooking pot", "planter"}, "Pot plant (cooking pot planter)"},
                       {"stove with cooking pot", "scene", {"cooking pot", "stove", "kitchen", "oven"}, "Stove with cooking pot"},
                       {"bowl", "similar", {"casserole", "bowl"}, "Casserole dish"},
                       {"teapot", "similar", {"cooking pot", "kettle"}, "Kettle pot"}}},
      {"frying pan", {{"stove with frying pan", "scene", {"frying pan", "stove", "kitchen"}, "Stove with frying pan"},
                      {"plate", "similar", {"frying pan", "pan", "crepe"}, "Crepe pan"},
                      {"cooking pot", "similar", {"sauté pan", "pot"}, "Deep saute pan"}}},
      {"bottle", {{"bottle rocket", "other-meaning", {"bottle", "rocket", "toy"}, "Bottle rocket"},
                  {"shelf with bottles", "scene", {"bottle", "bottles", "shelf", "bar"}, "Shelf of bottles"},
                  {"pitcher", "similar", {"bottle", "carafe"}, "Bottle carafe"},
                  {"glass", "similar", {"bottle", "jar"}, "Bottle jar"}}},
      {"pitcher", {{"ballplayer", "other-meaning", {"pitcher", "baseball", "player"}, "Baseball pitcher"},
                   {"table with pitcher", "scene", {"pitcher", "table", "jug"}, "Table with water pitcher"},
                   {"bottle", "similar", {"jug", "bottle"}, "Milk jug bottle"},
                   {"teapot", "similar", {"pitcher", "kettle"}, "Kettle pitcher"}}},
      {"teapot", {{"stove with teapot", "scene", {"teapot", "stove", "kitchen"}, "Stove with teapot"},
                  {"pitcher", "similar", {"tea kettle", "jug"}, "Tea kettle jug"},
                  {"cup", "similar", {"teapot", "tea set"}, "Teapot set cup"}}},
      {"knife", {{"table with cutlery", "scene", {"knife", "cutlery", "table", "dinner"}, "Dinner table with knife and fork"},
                 {"fork", "similar", {"knife", "cutlery"}, "Knife and fork set"},
                 {"spoon", "similar", {"butter knife", "spreader"}, "Butter knife spreader"}}},
      {"fork", {{"tuning fork", "other-meaning", {"fork", "tuning fork", "music"}, "Tuning fork"},
                {"bike fork", "other-meaning", {"fork", "bicycle", "bike"}, "Bike fork"},
                {"table with cutlery", "scene", {"fork", "cutlery", "table"}, "Table with cutlery"},
                {"spoon", "similar", {"fork", "spork"}, "Spork fork"}}},
      {"spoon", {{"spoon lure", "other-meaning", {"spoon", "fishing", "lure"}, "Spoon lure"},
                 {"table with cutlery", "scene", {"spoon", "cutlery", "table"}, "Table set with spoons"},
                 {"fork", "similar", {"spoon", "cutlery"}, "Spoon fork"},
                 {"knife", "similar", {"spoon", "spatula"}, "Spoon spatula"}}},
  };
  return k;
}

const std::vector<std::string>& Adjectives() {
  static const std::vector<std::string> k = {"ceramic", "white", "blue", "red", "steel", "plastic", "vintage",
                                             "modern", "large", "small", "lowpoly", "realistic", "black", "classic"};
  return k;
}

const std::vector<std::string>& Licences() {
  static const std::vector<std::string> k = {"CC BY 4.0", "CC BY 4.0", "CC0 1.0", "CC BY-SA 4.0", "CC BY-NC 4.0"};
  return k;
}

std::string Capitalised(std::string s) {
  if (!s.empty()) s[0] = char(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

template <typename T>
const T& Pick(Rng& g, const std::vector<T>& v) { return v[g.Below(v.size())]; }

// How uploaders name a model of class word `w`.
std::string UploaderName(Rng& g, const std::string& w, const std::string& adj, int n) {
  switch (g.Below(6)) {
    case 0: return Capitalised(w);
    case 1: return Capitalised(adj) + " " + w;
    case 2: { std::string s = w; std::replace(s.begin(), s.end(), ' ', '_'); return s + "_" + std::to_string(n); }
    case 3: return "Low poly " + w;
    case 4: return Capitalised(w) + " 3D model";
    default: return Capitalised(adj) + " " + Capitalised(w) + " v" + std::to_string(1 + g.Below(3));
  }
}

struct Planned {
  std::string kind, cls, role, name;
  std::vector<std::string> tags;
};

}  // namespace

MakeDatabaseSummary MakeDatabase(const MakeDatabaseOptions& options, const std::string& command_line) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  Rng rng(options.seed);
  const LabelSet labels = LabelSet::Default();

  // Plan every model first (names, tags, roles), then build them.
  std::vector<Planned> plan;
  for (const auto& cls : kitchen::ObjectClasses()) {
    const auto& label = labels.labels().at(cls);
    for (int i = 0; i < options.instances_per_class; ++i) {
      std::vector<std::string> words = {cls};
      words.insert(words.end(), label.synonyms.begin(), label.synonyms.end());
      const std::string word = rng.Uniform() < 0.6 ? cls : Pick(rng, words);
      const std::string a1 = Pick(rng, Adjectives()), a2 = Pick(rng, Adjectives());
      Planned p{cls, cls, "object", UploaderName(rng, word, a1, i + 1), {word, a1, a2, "kitchen"}};
      if (word != cls && rng.Uniform() < 0.5) p.tags.push_back(cls);
      plan.push_back(p);
    }
    for (const auto& o : OutlierPlan().at(cls)) {
      for (int i = 0; i < options.outliers_per_kind; ++i) {
        std::vector<std::string> tags = o.tags;
        tags.push_back(Pick(rng, Adjectives()));
        const std::string cls_of = o.role == "similar" ? o.kind : (o.role == "scene" ? "scene" : o.kind);
        plan.push_back({o.kind, cls_of, o.role, o.name + (i ? " " + std::to_string(i + 1) : ""), tags});
      }
    }
  }

  EnsureDirectory(options.out / "models");
  nlohmann::json catalog_models = nlohmann::json::array();
  nlohmann::json truth_models = nlohmann::json::object();
  MakeDatabaseSummary summary;
  summary.min_faces = std::size_t(-1);
  Progress progress("make-database", plan.size());
  static const std::vector<std::string> kFormats = {".obj", ".obj", ".obj", ".stl", ".stl", ".ply", ".ply",
                                                    ".off", ".glb", ".glb", ".dae", ".fbx"};
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const Planned& p = plan[i];
    Rng g = rng.Fork(i);
    const int detail = int(g.Below(8));
    const Mesh mesh = kitchen::Build(p.kind, g, detail);
    const std::string ext = Pick(g, kFormats);
    MeshWriteOptions w;
    std::string stated_units, stated_up;
    if (ext == ".obj" || ext == ".stl" || ext == ".ply" || ext == ".off" || ext == ".dae") {
      const double u = g.Uniform();
      w.metres_per_unit = u < 0.5 ? 1.0 : (u < 0.8 ? 0.01 : 0.001);
      w.up_axis = g.Uniform() < 0.6 ? "+z" : "+y";
      if (ext != ".dae" && g.Uniform() < 0.5) {  // half the uploaders say what they used
        stated_units = w.metres_per_unit == 1.0 ? "m" : (w.metres_per_unit == 0.01 ? "cm" : "mm");
        stated_up = w.up_axis;
      }
    }
    const std::string uid = Sha256Hex(std::to_string(options.seed) + "/" + std::to_string(i)).substr(0, 16);
    const std::string file = "models/" + uid + ext;
    WriteMesh(options.out / file, mesh, w);

    ModelRecord r;
    r.uid = uid;
    r.name = p.name;
    r.tags = p.tags;
    r.licence = Pick(g, Licences());
    r.author = "uploader" + std::to_string(g.Below(400));
    r.source_url = "https://models.example/" + uid;
    r.file_name = file;
    r.sha256 = Sha256File(options.out / file);
    r.popularity = std::floor(std::exp(g.Uniform(0.0, 9.0)));
    r.units = stated_units;
    r.up_axis = stated_up;
    nlohmann::json entry = r.ToJson();
    entry.erase("score");
    catalog_models.push_back(entry);
    truth_models[uid] = {{"class", p.cls}, {"role", p.role}, {"shape", p.kind}, {"faces", mesh.num_faces()},
                         {"metres_per_unit", ext == ".glb" ? 1.0 : (ext == ".fbx" ? 0.01 : w.metres_per_unit)},
                         {"up_axis", ext == ".glb" || ext == ".fbx" ? "+y" : w.up_axis},
                         {"format", ext}};
    summary.models++;
    if (p.role != "object") summary.outliers++;
    summary.min_faces = std::min(summary.min_faces, mesh.num_faces());
    summary.max_faces = std::max(summary.max_faces, mesh.num_faces());
    progress.Tick();
  }
  progress.Finish();

  const nlohmann::json provenance = {{"tool", "protofind make-database"}, {"tool_version", kVersion},
                                     {"command_line", command_line},
                                     {"options", {{"seed", options.seed},
                                                  {"instances_per_class", options.instances_per_class},
                                                  {"outliers_per_kind", options.outliers_per_kind}}}};

  // Benchmark queries: each class's label and the label with qualifiers, kept when the first 12
  // results hold at least 8 models.
  std::vector<ModelRecord> records;
  for (const auto& m : catalog_models) records.push_back(ModelRecord::FromJson(m, "catalog"));
  nlohmann::json queries = nlohmann::json::array();
  for (const auto& cls : kitchen::ObjectClasses()) {
    std::vector<std::string> qs = {cls};
    for (int k = 0; k < 5; ++k) qs.push_back(Adjectives()[(std::hash<std::string>{}(cls) + std::size_t(k) * 3) % Adjectives().size()] + " " + cls);
    for (const auto& q : qs) {
      const auto top = RankRecords(records, labels, q, 12);
      if (top.size() >= 8 && std::find(queries.begin(), queries.end(), nlohmann::json{{"query", q}, {"label", cls}}) == queries.end()) {
        queries.push_back({{"query", q}, {"label", cls}});
      }
    }
  }
  summary.queries = queries.size();

  nlohmann::json catalog = {{"format", "protofind-catalog"}, {"format_version", 1}, {"made_with", provenance},
                            {"models", catalog_models}};
  nlohmann::json truth = {{"format", "protofind-truth"}, {"format_version", 1}, {"made_with", provenance},
                          {"comment", "what each model really is; selection never reads this file"},
                          {"models", truth_models}};
  nlohmann::json qdoc = {{"format", "protofind-queries"}, {"format_version", 1}, {"made_with", provenance},
                         {"queries", queries}};
  WriteFileAtomic(options.out / "truth.json", JsonText(truth, 1));
  WriteFileAtomic(options.out / "queries.json", JsonText(qdoc, 1));
  WriteFileAtomic(options.out / "catalog.json", JsonText(catalog, 1));  // last: its presence means complete
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace protofind
