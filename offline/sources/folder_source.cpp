// Local model folders and the ranking every source shares.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <set>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "formats/mesh_io.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {

nlohmann::json ModelRecord::ToJson() const {
  return {{"uid", uid},           {"name", name},       {"tags", tags},
          {"licence", licence},   {"author", author},   {"source_url", source_url},
          {"file", file_name},    {"sha256", sha256},   {"popularity", popularity},
          {"units", units},       {"up_axis", up_axis}, {"score", score}};
}

ModelRecord ModelRecord::FromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": a model entry is not an object");
  ModelRecord r;
  auto str = [&](const char* key, std::string* out, bool required) {
    if (!j.contains(key)) {
      if (required) throw InputError(where + ": a model entry has no \"" + key + "\"");
      return;
    }
    if (!j[key].is_string()) throw InputError(where + ": \"" + key + "\" of a model entry must be a string");
    *out = j[key].get<std::string>();
  };
  str("uid", &r.uid, true);
  const std::string at = where + ": model '" + r.uid + "'";
  str("name", &r.name, true);
  str("file", &r.file_name, true);
  str("licence", &r.licence, false);
  str("author", &r.author, false);
  str("source_url", &r.source_url, false);
  str("sha256", &r.sha256, false);
  str("units", &r.units, false);
  str("up_axis", &r.up_axis, false);
  if (j.contains("tags")) {
    if (!j["tags"].is_array()) throw InputError(at + ": \"tags\" must be a list of strings");
    for (const auto& t : j["tags"]) {
      if (!t.is_string()) throw InputError(at + ": a tag is not a string");
      r.tags.push_back(t.get<std::string>());
    }
  }
  if (j.contains("popularity")) {
    if (!j["popularity"].is_number()) throw InputError(at + ": \"popularity\" must be a number");
    r.popularity = j["popularity"].get<double>();
  }
  if (j.contains("score") && j["score"].is_number()) r.score = j["score"].get<double>();
  if (r.licence.empty()) r.licence = "unknown";
  if (r.uid.empty()) throw InputError(where + ": a model entry has an empty \"uid\"");
  if (r.uid.find_first_of("/\\") != std::string::npos || r.uid == "." || r.uid == "..") {
    throw InputError(at + ": uid must not contain path separators");
  }
  return r;
}

double RelevanceScore(const ModelRecord& record, const std::vector<std::string>& phrases,
                      const std::vector<std::string>& qualifiers) {
  const auto name_tokens = MatchTokens(record.name);
  std::vector<std::vector<std::string>> tag_tokens;
  for (const auto& t : record.tags) tag_tokens.push_back(MatchTokens(t));
  double best = 0.0;
  for (const auto& p : phrases) {
    const auto words = MatchTokens(p);
    if (ContainsPhrase(name_tokens, words)) best = std::max(best, 3.0);
    for (const auto& t : tag_tokens) {
      if (ContainsPhrase(t, words)) best = std::max(best, 2.0);
    }
  }
  if (best == 0.0) return 0.0;
  for (const auto& q : qualifiers) {
    const std::vector<std::string> word = {Singular(q)};
    bool found = ContainsPhrase(name_tokens, word);
    for (const auto& t : tag_tokens) found = found || ContainsPhrase(t, word);
    if (found) best += 0.5;
  }
  return best;
}

std::vector<ModelRecord> RankRecords(std::vector<ModelRecord> records, const LabelSet& labels,
                                     const std::string& query, std::size_t count) {
  const auto phrases = labels.SearchPhrases(query);
  const auto qualifiers = labels.Qualifiers(query);
  std::vector<ModelRecord> hits;
  for (auto& r : records) {
    r.score = RelevanceScore(r, phrases, qualifiers);
    if (r.score > 0.0) hits.push_back(std::move(r));
  }
  std::sort(hits.begin(), hits.end(), [](const ModelRecord& a, const ModelRecord& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.popularity != b.popularity) return a.popularity > b.popularity;
    return a.uid < b.uid;
  });
  if (hits.size() > count) hits.resize(count);
  return hits;
}

namespace {

// "025_mug" -> "mug", "065-a_cups" -> "cups", "cooking_pot" -> "cooking pot".
std::string ClassNameFromFolder(const std::string& folder) {
  static const std::regex kPrefix("^[0-9]+(-[a-z])?_");
  std::string s = std::regex_replace(folder, kPrefix, "");
  std::replace(s.begin(), s.end(), '_', ' ');
  return JoinTokens(Tokenize(s));
}

// A URDF beside a mesh states its scale (ROS packages do this instead of fixing the mesh).
std::string UnitsFromUrdf(const fs::path& mesh_path) {
  fs::path urdf = mesh_path;
  urdf.replace_extension(".urdf");
  std::error_code ec;
  if (!fs::is_regular_file(urdf, ec)) return "";
  std::ifstream in(urdf);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  static const std::regex kMesh("<mesh[^>]*scale=\"([-0-9.eE+]+)\\s+([-0-9.eE+]+)\\s+([-0-9.eE+]+)\"");
  std::smatch m;
  if (!std::regex_search(text, m, kMesh)) return "";
  try {
    const double sx = std::stod(m[1]), sy = std::stod(m[2]), sz = std::stod(m[3]);
    if (sx > 0 && std::abs(sx - sy) < 1e-9 * sx && std::abs(sx - sz) < 1e-9 * sx) return m[1];
    PF_LOG_WARN("{}: non-uniform scale {} {} {}; using {} for the mesh", urdf.string(), sx, sy, sz,
                std::cbrt(sx * sy * sz));
    return std::to_string(std::cbrt(sx * sy * sz));
  } catch (const std::exception&) {
    return "";
  }
}

bool IsMeshFile(const fs::path& p) { return IsMeshFileExtension(p.extension().string()); }

class FolderSource : public ModelSource {
 public:
  FolderSource(fs::path root, LabelSet labels) : root_(std::move(root)), labels_(std::move(labels)) {
    std::error_code ec;
    if (!fs::is_directory(root_, ec)) throw InputError(root_.string() + ": model source folder does not exist");
    const fs::path catalog = root_ / "catalog.json";
    if (fs::is_regular_file(catalog, ec)) LoadCatalog(catalog);
    else ScanFolders();
  }

  std::vector<ModelRecord> Search(const std::string& query, std::size_t count) override {
    return RankRecords(records_, labels_, query, count);
  }

  std::string Fetch(const ModelRecord& record, const fs::path& destination) override {
    const fs::path src = root_ / record.file_name;
    const std::string bytes = ReadFileBytes(src);
    const std::string sha = Sha256Hex(bytes);
    if (!record.sha256.empty() && record.sha256 != sha) {
      throw InputError(src.string() + ": SHA-256 is " + sha + " but the catalog says " + record.sha256);
    }
    WriteFileAtomic(destination, bytes);
    return sha;
  }

  std::string Describe() const override { return "folder:" + fs::absolute(root_).string(); }

  // Every record, for the server.
  const std::vector<ModelRecord>& records() const { return records_; }

 private:
  void LoadCatalog(const fs::path& catalog) {
    const nlohmann::json doc = ReadJsonFile(catalog);
    if (!doc.is_object() || !doc.contains("models") || !doc["models"].is_array()) {
      throw InputError(catalog.string() + ": expected an object with a \"models\" list");
    }
    std::set<std::string> uids;
    for (const auto& m : doc["models"]) {
      ModelRecord r = ModelRecord::FromJson(m, catalog.string());
      if (!uids.insert(r.uid).second) throw InputError(catalog.string() + ": uid '" + r.uid + "' appears twice");
      records_.push_back(std::move(r));
    }
  }

  void ScanFolders() {
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(root_)) entries.push_back(e.path());
    std::sort(entries.begin(), entries.end());
    for (const auto& e : entries) {
      if (fs::is_directory(e)) {
        const std::string cls = ClassNameFromFolder(e.filename().string());
        std::vector<fs::path> files;
        for (const auto& f : fs::recursive_directory_iterator(e)) {
          if (f.is_regular_file() && IsMeshFile(f.path())) files.push_back(f.path());
        }
        std::sort(files.begin(), files.end());
        for (const auto& f : files) {
          Add(f, files.size() == 1 ? e.filename().string() : f.stem().string(), {cls});
        }
      } else if (IsMeshFile(e)) {
        // A flat folder: the file's own name is all there is.
        Add(e, e.stem().string(), {ClassNameFromFolder(e.stem().string())});
      }
    }
  }

  void Add(const fs::path& file, const std::string& name, std::vector<std::string> tags) {
    ModelRecord r;
    r.file_name = fs::relative(file, root_).generic_string();
    r.uid = r.file_name;
    std::replace(r.uid.begin(), r.uid.end(), '/', '-');
    r.name = name;
    std::replace(r.name.begin(), r.name.end(), '_', ' ');
    r.tags = std::move(tags);
    r.licence = "unknown";
    r.source_url = "file://" + fs::absolute(file).string();
    r.units = UnitsFromUrdf(file);
    records_.push_back(std::move(r));
  }

  fs::path root_;
  LabelSet labels_;
  std::vector<ModelRecord> records_;
};

}  // namespace

std::unique_ptr<ModelSource> MakeFolderSource(const fs::path& root, LabelSet labels) {
  return std::make_unique<FolderSource>(root, std::move(labels));
}

std::vector<ModelRecord> AllFolderRecords(const ModelSource& source) {
  const auto* folder = dynamic_cast<const FolderSource*>(&source);
  if (folder == nullptr) throw Error(ExitCode::kInternal, "AllFolderRecords: not a folder source");
  return folder->records();
}

fs::path DefaultCacheDir() {
  if (const char* d = std::getenv("PROTOFIND_CACHE_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_CACHE_HOME"); d && *d) return fs::path(d) / "protofind";
  if (const char* d = std::getenv("HOME"); d && *d) return fs::path(d) / ".cache" / "protofind";
  return fs::temp_directory_path() / "protofind-cache";
}

std::unique_ptr<ModelSource> MakeModelSource(const std::string& spec, const LabelSet& labels,
                                             const fs::path& cache_dir) {
  if (spec.rfind("http://", 0) == 0 || spec.rfind("https://", 0) == 0) {
    HttpSourceOptions o;
    o.base_url = spec;
    o.cache_dir = cache_dir;
    return MakeHttpSource(o);
  }
  return MakeFolderSource(spec, labels);
}

}  // namespace protofind
