// HTTP client for a model search service in the Sketchfab Data API v3 shape:
//   GET {base}/v3/search?type=models&q=LABEL&count=N[&cursor=K]  -> {"results": [...], "cursors": {"next": ...}}
//   GET {base}/v3/models/{uid}/download                          -> {"source"|"glb": {"url", "size", "sha256"?}}
// with the API token from an environment variable as "Authorization: Token <token>".
#include <httplib.h>

#include <cstdlib>
#include <fstream>
#include <regex>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {
namespace {

struct Url {
  std::string origin;  // scheme://host[:port]
  std::string path;    // starting with '/', may be empty
};

Url ParseUrl(const std::string& url, const std::string& what) {
  static const std::regex kUrl(R"(^(https?://[^/?#]+)([^#]*)$)");
  std::smatch m;
  if (!std::regex_match(url, m, kUrl)) {
    throw UsageError(what + ": '" + url + "' is not an http(s) address (expected http://host[:port][/path])");
  }
  Url u{m[1], m[2]};
  while (!u.path.empty() && u.path.back() == '/') u.path.pop_back();
  return u;
}

std::string Snippet(const std::string& body) {
  std::string s = body.substr(0, 200);
  for (char& c : s) if (c == '\n' || c == '\r') c = ' ';
  return s;
}

class HttpSource : public ModelSource {
 public:
  explicit HttpSource(HttpSourceOptions options) : options_(std::move(options)) {
    base_ = ParseUrl(options_.base_url, "--source");
    if (const char* t = std::getenv(options_.token_env.c_str()); t && *t) token_ = t;
  }

  std::vector<ModelRecord> Search(const std::string& query, std::size_t count) override {
    std::vector<ModelRecord> out;
    std::string cursor;
    for (int page = 0; out.size() < count && page < 100; ++page) {
      std::string path = base_.path + "/v3/search?type=models&q=" + httplib::detail::encode_query_param(query) +
                         "&count=" + std::to_string(std::min<std::size_t>(24, count - out.size()));
      if (!cursor.empty()) path += "&cursor=" + httplib::detail::encode_query_param(cursor);
      const nlohmann::json doc = GetJson(base_.origin, path);
      const std::string where = base_.origin + path;
      if (!doc.is_object() || !doc.contains("results") || !doc["results"].is_array()) {
        throw NetworkError(where + ": answer has no \"results\" list");
      }
      for (const auto& r : doc["results"]) {
        out.push_back(RecordFromResult(r, where));
        if (out.size() == count) break;
      }
      cursor.clear();
      if (doc.contains("cursors") && doc["cursors"].is_object() && doc["cursors"].contains("next") &&
          doc["cursors"]["next"].is_string()) {
        cursor = doc["cursors"]["next"].get<std::string>();
      }
      if (cursor.empty() || doc["results"].empty()) break;
    }
    return out;
  }

  std::string Fetch(const ModelRecord& record, const fs::path& destination) override {
    const fs::path index = IndexPath(record.uid);
    // A cached copy needs no network at all.
    if (!index.empty()) {
      std::error_code ec;
      if (fs::is_regular_file(index, ec)) {
        try {
          const std::string sha = nlohmann::json::parse(ReadFileBytes(index)).at("sha256").get<std::string>();
          if (TryCopyFromCache(sha, destination)) {
            PF_LOG_DEBUG("{}: from the cache ({})", record.uid, sha.substr(0, 12));
            return sha;
          }
        } catch (const std::exception&) {
          PF_LOG_WARN("{}: damaged cache entry, fetching again", index.string());
        }
      }
    }

    const std::string path = base_.path + "/v3/models/" + httplib::detail::encode_query_param(record.uid) + "/download";
    const nlohmann::json doc = GetJson(base_.origin, path);
    const std::string where = base_.origin + path;
    const nlohmann::json* entry = nullptr;
    for (const char* key : {"source", "glb", "gltf"}) {
      if (doc.is_object() && doc.contains(key) && doc[key].is_object() && doc[key].contains("url") &&
          doc[key]["url"].is_string()) {
        entry = &doc[key];
        break;
      }
    }
    if (entry == nullptr) throw NetworkError(where + ": answer names no download (\"source\", \"glb\" or \"gltf\" with a \"url\")");
    const std::string url = (*entry)["url"].get<std::string>();
    const std::string declared_sha = entry->value("sha256", std::string());
    const long long declared_size = entry->contains("size") && (*entry)["size"].is_number_integer()
                                        ? (*entry)["size"].get<long long>() : -1;
    if (!declared_sha.empty() && TryCopyFromCache(declared_sha, destination)) {
      WriteIndex(record.uid, declared_sha);
      return declared_sha;
    }

    const std::string sha = Download(url, declared_size, declared_sha, destination);
    StoreInCache(sha, destination);
    WriteIndex(record.uid, sha);
    return sha;
  }

  std::string Describe() const override { return base_.origin + base_.path; }

 private:
  httplib::Headers Headers() const {
    httplib::Headers h = {{"Accept", "application/json"}, {"User-Agent", "protofind"}};
    if (!token_.empty()) h.emplace("Authorization", "Token " + token_);
    return h;
  }

  std::unique_ptr<httplib::Client> MakeClient(const std::string& origin) const {
    auto c = std::make_unique<httplib::Client>(origin);
    const auto sec = static_cast<time_t>(options_.timeout_s);
    const auto usec = static_cast<time_t>((options_.timeout_s - double(sec)) * 1e6);
    c->set_connection_timeout(sec, usec);
    c->set_read_timeout(sec, usec);
    c->set_follow_location(true);
    return c;
  }

  void CheckStatus(const httplib::Result& res, const std::string& where) const {
    if (!res) {
      throw NetworkError(where + ": no answer (" + httplib::to_string(res.error()) +
                         "); is the model server running and reachable?");
    }
    if (res->status == 401 || res->status == 403) {
      throw NetworkError(where + ": HTTP " + std::to_string(res->status) +
                         " (not authorised); set the API token in $" + options_.token_env);
    }
    if (res->status != 200) {
      throw NetworkError(where + ": HTTP " + std::to_string(res->status) + " " + Snippet(res->body));
    }
  }

  nlohmann::json GetJson(const std::string& origin, const std::string& path) const {
    const std::string where = origin + path;
    auto client = MakeClient(origin);
    const auto res = client->Get(path, Headers());
    CheckStatus(res, where);
    try {
      return nlohmann::json::parse(res->body);
    } catch (const nlohmann::json::exception&) {
      throw NetworkError(where + ": answer is not valid JSON: " + Snippet(res->body));
    }
  }

  ModelRecord RecordFromResult(const nlohmann::json& r, const std::string& where) const {
    if (!r.is_object() || !r.contains("uid") || !r["uid"].is_string()) {
      throw NetworkError(where + ": a result has no string \"uid\"");
    }
    ModelRecord m;
    m.uid = r["uid"].get<std::string>();
    if (m.uid.empty() || m.uid.find_first_of("/\\") != std::string::npos) {
      throw NetworkError(where + ": result uid '" + m.uid + "' is not usable");
    }
    m.name = r.value("name", m.uid);
    if (r.contains("tags") && r["tags"].is_array()) {
      for (const auto& t : r["tags"]) {
        if (t.is_string()) m.tags.push_back(t.get<std::string>());
        else if (t.is_object() && t.contains("name") && t["name"].is_string()) m.tags.push_back(t["name"].get<std::string>());
      }
    }
    m.licence = "unknown";
    if (r.contains("license")) {
      const auto& l = r["license"];
      if (l.is_string()) m.licence = l.get<std::string>();
      else if (l.is_object() && l.contains("label") && l["label"].is_string()) m.licence = l["label"].get<std::string>();
    }
    if (r.contains("user") && r["user"].is_object()) m.author = r["user"].value("username", "");
    m.source_url = r.value("viewerUrl", base_.origin + "/models/" + m.uid);
    if (r.contains("viewCount") && r["viewCount"].is_number()) m.popularity = r["viewCount"].get<double>();
    // Fields a protofind server adds; a real service leaves them out.
    if (r.contains("protofind") && r["protofind"].is_object()) {
      const auto& p = r["protofind"];
      m.file_name = p.value("file", "");
      m.units = p.value("units", "");
      m.up_axis = p.value("up_axis", "");
      m.sha256 = p.value("sha256", "");
    }
    if (m.file_name.empty()) m.file_name = m.uid + ".glb";
    return m;
  }

  std::string Download(const std::string& url, long long declared_size, const std::string& declared_sha,
                       const fs::path& destination) const {
    const Url u = ParseUrl(url, "download address");
    auto client = MakeClient(u.origin);
    if (destination.has_parent_path()) EnsureDirectory(destination.parent_path());
    AtomicOutput out(destination);
    std::ofstream file(out.temp_path(), std::ios::binary);
    if (!file) throw OutputError(destination.string() + ": cannot open for writing");
    Sha256 hash;
    long long received = 0;
    long long content_length = -1;
    const auto res = client->Get(
        u.path.empty() ? "/" : u.path, Headers(),
        [&](const httplib::Response& r) {
          if (r.has_header("Content-Length")) content_length = std::stoll(r.get_header_value("Content-Length"));
          return true;
        },
        [&](const char* data, std::size_t n) {
          if (n) {
            file.write(data, std::streamsize(n));
            hash.Update(data, n);
            received += static_cast<long long>(n);
          }
          return bool(file);
        });
    if (!res && received > 0) {
      throw NetworkError(url + ": download broke off after " + std::to_string(received) +
                         " bytes (" + httplib::to_string(res.error()) + "); nothing was kept");
    }
    CheckStatus(res, url);
    file.close();
    if (!file) throw OutputError(destination.string() + ": write failed");
    const long long expected = content_length >= 0 ? content_length : declared_size;
    if (expected >= 0 && received != expected) {
      throw NetworkError(url + ": download broke off after " + std::to_string(received) + " of " +
                         std::to_string(expected) + " bytes; nothing was kept");
    }
    const std::string sha = hash.HexDigest();
    if (!declared_sha.empty() && sha != declared_sha) {
      throw NetworkError(url + ": downloaded file has SHA-256 " + sha + ", the server said " + declared_sha);
    }
    out.Commit();
    return sha;
  }

  fs::path IndexPath(const std::string& uid) const {
    if (options_.cache_dir.empty()) return {};
    return options_.cache_dir / "index" / (Sha256Hex(Describe() + "\n" + uid) + ".json");
  }
  fs::path BlobPath(const std::string& sha) const { return options_.cache_dir / "blobs" / sha; }

  bool TryCopyFromCache(const std::string& sha, const fs::path& destination) const {
    if (options_.cache_dir.empty()) return false;
    const fs::path blob = BlobPath(sha);
    std::error_code ec;
    if (!fs::is_regular_file(blob, ec)) return false;
    const std::string bytes = ReadFileBytes(blob);
    if (Sha256Hex(bytes) != sha) {
      PF_LOG_WARN("{}: cached file is damaged; removing it", blob.string());
      fs::remove(blob, ec);
      return false;
    }
    WriteFileAtomic(destination, bytes);
    return true;
  }

  void StoreInCache(const std::string& sha, const fs::path& file) const {
    if (options_.cache_dir.empty()) return;
    try {
      WriteFileAtomic(BlobPath(sha), ReadFileBytes(file));
    } catch (const Error& e) {
      PF_LOG_WARN("download cache: {}", e.what());  // the cache is an optimisation only
    }
  }

  void WriteIndex(const std::string& uid, const std::string& sha) const {
    const fs::path index = IndexPath(uid);
    if (index.empty()) return;
    try {
      WriteFileAtomic(index, JsonText(nlohmann::json{{"source", Describe()}, {"uid", uid}, {"sha256", sha}}));
    } catch (const Error& e) {
      PF_LOG_WARN("download cache: {}", e.what());
    }
  }

  HttpSourceOptions options_;
  Url base_;
  std::string token_;
};

}  // namespace

std::unique_ptr<ModelSource> MakeHttpSource(const HttpSourceOptions& options) {
  return std::make_unique<HttpSource>(options);
}

}  // namespace protofind
