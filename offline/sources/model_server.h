#pragma once
// serve-models: a local model folder served over the search protocol that the HTTP source
// speaks (Sketchfab Data API v3 shape), so that a lab can share one model database with its
// robots, and so that the tests exercise the HTTP client for real.
#include <filesystem>
#include <memory>
#include <string>

#include "offline/sources/labels.h"

namespace protofind {

struct ModelServerOptions {
  std::filesystem::path root;   // a model folder (catalog.json or class folders)
  std::string host = "127.0.0.1";  // address to listen on
  int port = 8080;              // 0: any free port (see ModelServer::port())
  std::string token;            // when set, requests must carry "Authorization: Token <token>"
  int max_page = 24;            // largest page a search answers (as Sketchfab's)
  void Check() const;
};

class ModelServer {
 public:
  ModelServer(const ModelServerOptions& options, LabelSet labels);
  ~ModelServer();
  // Binds the port; NetworkError when it cannot.
  void Bind();
  int port() const;
  // Serves until Stop() (from another thread or a signal handler thread).
  void Serve();
  void Stop();
  // Model files sent so far (the tests use it to see that a cache works).
  std::size_t files_served() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace protofind
