#pragma once
// fetch-models: label -> the first N models of a source, downloaded, checked and listed in a
// manifest that every later stage reads.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace protofind {

struct FetchOptions {
  std::string query;                 // the object's name, e.g. "cooking pot"
  std::string source;                // a model folder or an http(s) search service address
  std::filesystem::path out;         // output folder: manifest.json and models/
  std::size_t count = 12;            // how many results to take (the paper takes 12)
  std::filesystem::path labels;      // extra labels file merged into the shipped one; optional
  std::filesystem::path cache_dir;   // download cache; empty: the default cache
  bool no_cache = false;             // do not use a download cache
  void Check() const;
};

struct FetchSummary {
  std::size_t results = 0;   // models the source returned
  std::size_t fetched = 0;   // downloaded and loadable
  std::size_t rejected = 0;  // failed to download or to load; listed in the manifest
  double seconds = 0.0;
  std::filesystem::path manifest;
};

FetchSummary FetchModels(const FetchOptions& options, const std::string& command_line);

// Reads a manifest written by FetchModels (or by morph-models); InputError naming the file.
nlohmann::json ReadModelManifest(const std::filesystem::path& path);

}  // namespace protofind
