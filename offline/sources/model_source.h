#pragma once
// A model source answers "label -> ranked results" and "result -> mesh file": the "internet
// database" of Klank et al. 2009. Implementations: a local folder (class folders or a catalog
// file) and an HTTP client for a search API in the Sketchfab Data API v3 shape.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "offline/sources/labels.h"

namespace protofind {

struct ModelRecord {
  std::string uid;                // stable id within the source
  std::string name;               // as the uploader wrote it
  std::vector<std::string> tags;  // as the uploader wrote them
  std::string licence;            // e.g. "CC BY 4.0"; "unknown" when the source does not say
  std::string author;
  std::string source_url;         // where a person can see the model
  std::string file_name;          // the mesh file's name (its extension tells the format)
  std::string sha256;             // of the mesh file, when the source states it
  double popularity = 0.0;        // views/likes or the like; ranks equal matches
  // Unit and up axis as the uploader stated them ("" or "auto" when not stated); they become
  // MeshLoadOptions for the file.
  std::string units;
  std::string up_axis;
  double score = 0.0;             // relevance to the query, filled by Search

  nlohmann::json ToJson() const;
  static ModelRecord FromJson(const nlohmann::json& j, const std::string& where);
};

class ModelSource {
 public:
  virtual ~ModelSource() = default;
  // The first `count` models for the query, best first. Nothing found is an empty list.
  virtual std::vector<ModelRecord> Search(const std::string& query, std::size_t count) = 0;
  // Puts the record's mesh file at `destination` (written under a temporary name, then
  // renamed). Returns the file's SHA-256.
  virtual std::string Fetch(const ModelRecord& record, const std::filesystem::path& destination) = 0;
  // Where the models come from, for manifests ("folder:/data/ycb", "http://127.0.0.1:8080").
  virtual std::string Describe() const = 0;
};

// Relevance of a record to a query: the best search phrase (label, synonym or child label) found
// as whole words in the name (weight 3) or the tags (weight 2), plus 0.5 for each qualifier word
// of the query ("white", "large") found in either. 0 when no phrase matches.
double RelevanceScore(const ModelRecord& record, const std::vector<std::string>& phrases,
                      const std::vector<std::string>& qualifiers);

// Ranks `records` for the query and keeps the first `count`: by relevance, then popularity, then
// uid, so that the order is total and repeatable.
std::vector<ModelRecord> RankRecords(std::vector<ModelRecord> records, const LabelSet& labels,
                                     const std::string& query, std::size_t count);

// A local model folder, in either layout:
//  - a catalog file `catalog.json` at the root ({"models": [{uid, name, tags, file, ...}]});
//  - one subfolder per class (YCB "025_mug/textured.obj", ModelNet "mug/train/mug_0001.off"):
//    the class name (leading digits and underscores dropped) becomes the record's tag, the file
//    or model folder name its name.
std::unique_ptr<ModelSource> MakeFolderSource(const std::filesystem::path& root, LabelSet labels);

struct HttpSourceOptions {
  std::string base_url;                           // e.g. http://127.0.0.1:8080 (without /v3)
  std::string token_env = "PROTOFIND_API_TOKEN";  // environment variable holding the API token
  std::filesystem::path cache_dir;                // download cache; empty: no cache
  double timeout_s = 30.0;                        // connect and read timeout
};
std::unique_ptr<ModelSource> MakeHttpSource(const HttpSourceOptions& options);

// Every record of a folder source (for serve-models); InternalError for other sources.
std::vector<ModelRecord> AllFolderRecords(const ModelSource& source);

// "http://..." or "https://..." gives the HTTP client, anything else a folder.
std::unique_ptr<ModelSource> MakeModelSource(const std::string& spec, const LabelSet& labels,
                                             const std::filesystem::path& cache_dir);

// Default download cache: $PROTOFIND_CACHE_DIR, else $XDG_CACHE_HOME/protofind, else
// ~/.cache/protofind.
std::filesystem::path DefaultCacheDir();

}  // namespace protofind
