#include "offline/sources/model_server.h"

#include <httplib.h>

#include <map>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {

void ModelServerOptions::Check() const {
  if (root.empty()) throw UsageError("--root: a model folder is required");
  if (port < 0 || port > 65535) throw UsageError("--port: " + std::to_string(port) + " is not a port (0-65535)");
  if (max_page < 1) throw UsageError("max_page: must be >= 1");
}

struct ModelServer::Impl {
  ModelServerOptions options;
  LabelSet labels;
  std::unique_ptr<ModelSource> source;
  std::vector<ModelRecord> records;
  std::map<std::string, std::size_t> by_uid;
  std::map<std::string, std::string> sha_cache;
  std::mutex sha_mutex;
  httplib::Server server;
  int port = -1;
  std::atomic<std::size_t> files_served{0};

  bool Authorised(const httplib::Request& req, httplib::Response& res) {
    if (options.token.empty()) return true;
    if (req.get_header_value("Authorization") == "Token " + options.token) return true;
    res.status = 401;
    res.set_content(R"({"detail":"Authentication credentials were not provided or are wrong."})", "application/json");
    return false;
  }

  std::string Origin(const httplib::Request& req) const {
    const std::string host = req.get_header_value("Host");
    return "http://" + (host.empty() ? options.host + ":" + std::to_string(port) : host);
  }

  std::string Sha(const ModelRecord& r) {
    std::lock_guard lock(sha_mutex);
    auto it = sha_cache.find(r.uid);
    if (it != sha_cache.end()) return it->second;
    const std::string sha = r.sha256.empty() ? Sha256File(options.root / r.file_name) : r.sha256;
    sha_cache[r.uid] = sha;
    return sha;
  }

  void Search(const httplib::Request& req, httplib::Response& res) {
    if (!Authorised(req, res)) return;
    if (req.get_param_value("type") != "models") {
      res.status = 400;
      res.set_content(R"({"detail":"only type=models is served"})", "application/json");
      return;
    }
    const std::string q = req.get_param_value("q");
    std::size_t count = 24, cursor = 0;
    try {
      if (req.has_param("count")) count = std::stoul(req.get_param_value("count"));
      if (req.has_param("cursor")) cursor = std::stoul(req.get_param_value("cursor"));
    } catch (const std::exception&) {
      res.status = 400;
      res.set_content(R"({"detail":"count and cursor must be whole numbers"})", "application/json");
      return;
    }
    count = std::clamp<std::size_t>(count, 1, std::size_t(options.max_page));
    // One entry past the page tells whether a further page exists.
    const auto ranked = RankRecords(records, labels, q, cursor + count + 1);
    const bool more = ranked.size() > cursor + count;
    nlohmann::json results = nlohmann::json::array();
    const std::string origin = Origin(req);
    for (std::size_t i = cursor; i < std::min(ranked.size(), cursor + count); ++i) {
      const ModelRecord& r = ranked[i];
      nlohmann::json tags = nlohmann::json::array();
      for (const auto& t : r.tags) tags.push_back({{"name", t}, {"slug", t}});
      results.push_back({{"uid", r.uid},
                         {"name", r.name},
                         {"tags", tags},
                         {"license", {{"label", r.licence}}},
                         {"user", {{"username", r.author}}},
                         {"viewerUrl", origin + "/models/" + r.uid},
                         {"viewCount", r.popularity},
                         {"isDownloadable", true},
                         {"protofind", {{"file", fs::path(r.file_name).filename().string()},
                                        {"units", r.units},
                                        {"up_axis", r.up_axis}}}});
    }
    nlohmann::json doc = {{"results", results},
                          {"cursors", {{"next", more ? nlohmann::json(std::to_string(cursor + count)) : nlohmann::json()},
                                       {"previous", nullptr}}}};
    res.set_content(JsonText(doc), "application/json");
  }

  const ModelRecord* Find(const std::string& uid) const {
    auto it = by_uid.find(uid);
    return it == by_uid.end() ? nullptr : &records[it->second];
  }

  void Download(const httplib::Request& req, httplib::Response& res) {
    if (!Authorised(req, res)) return;
    const ModelRecord* r = Find(req.matches[1]);
    if (r == nullptr) {
      res.status = 404;
      res.set_content(R"({"detail":"Not found."})", "application/json");
      return;
    }
    const fs::path file = options.root / r->file_name;
    std::error_code ec;
    const auto size = fs::file_size(file, ec);
    if (ec) {
      res.status = 500;
      res.set_content(R"({"detail":"model file missing on the server"})", "application/json");
      return;
    }
    nlohmann::json doc = {{"source", {{"url", Origin(req) + "/files/" + r->uid},
                                      {"size", size},
                                      {"sha256", Sha(*r)},
                                      {"filename", fs::path(r->file_name).filename().string()}}}};
    res.set_content(JsonText(doc), "application/json");
  }

  void File(const httplib::Request& req, httplib::Response& res) {
    if (!Authorised(req, res)) return;
    const ModelRecord* r = Find(req.matches[1]);
    if (r == nullptr) {
      res.status = 404;
      return;
    }
    try {
      res.set_content(ReadFileBytes(options.root / r->file_name), "application/octet-stream");
      files_served++;
    } catch (const Error& e) {
      res.status = 500;
      res.set_content(e.what(), "text/plain");
    }
  }
};

ModelServer::ModelServer(const ModelServerOptions& options, LabelSet labels) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->labels = std::move(labels);
  impl_->source = MakeFolderSource(options.root, impl_->labels);
  impl_->records = AllFolderRecords(*impl_->source);
  for (std::size_t i = 0; i < impl_->records.size(); ++i) impl_->by_uid[impl_->records[i].uid] = i;
  Impl* p = impl_.get();
  p->server.Get("/v3/search", [p](const httplib::Request& q, httplib::Response& r) { p->Search(q, r); });
  p->server.Get(R"(/v3/models/([^/]+)/download)", [p](const httplib::Request& q, httplib::Response& r) { p->Download(q, r); });
  p->server.Get(R"(/files/([^/]+))", [p](const httplib::Request& q, httplib::Response& r) { p->File(q, r); });
}

ModelServer::~ModelServer() { Stop(); }

void ModelServer::Bind() {
  auto& o = impl_->options;
  if (o.port == 0) {
    impl_->port = impl_->server.bind_to_any_port(o.host);
    if (impl_->port < 0) throw NetworkError(o.host + ": cannot bind any port");
  } else {
    if (!impl_->server.bind_to_port(o.host, o.port)) {
      throw NetworkError(o.host + ":" + std::to_string(o.port) + ": cannot listen (port in use or not allowed)");
    }
    impl_->port = o.port;
  }
  PF_LOG_INFO("serving {} models from {} on http://{}:{}", impl_->records.size(), o.root.string(), o.host, impl_->port);
}

int ModelServer::port() const { return impl_->port; }

std::size_t ModelServer::files_served() const { return impl_->files_served.load(); }

void ModelServer::Serve() { impl_->server.listen_after_bind(); }

void ModelServer::Stop() {
  if (impl_) impl_->server.stop();
}

}  // namespace protofind
