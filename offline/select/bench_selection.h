#pragma once
// bench-selection: many queries against a generated database, the inlier sets scored against
// its truth file: precision and recall overall and per query, and Klank et al.'s Table I.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "offline/select/selection.h"

namespace protofind {

struct BenchSelectionOptions {
  std::filesystem::path database;  // folder written by make-database
  int queries = 50;                // how many of the database's queries to run
  std::size_t count = 12;          // results per query (the paper's 12)
  std::filesystem::path json;      // optional report file
  int threads = 0;                 // 0: all cores
  SelectionOptions selection;
  void Check() const;
};

// Returns the report (also written to options.json when set); prints the tables to `out`.
nlohmann::json BenchSelection(const BenchSelectionOptions& options, std::ostream& out, const std::string& command_line);

}  // namespace protofind
