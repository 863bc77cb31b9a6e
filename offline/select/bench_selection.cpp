#include "offline/select/bench_selection.h"

#include <tbb/parallel_for.h>

#include <chrono>
#include <iomanip>
#include <map>
#include <mutex>
#include <ostream>
#include <set>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/threading.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"
#include "offline/sources/model_source.h"

namespace fs = std::filesystem;

namespace protofind {

void BenchSelectionOptions::Check() const {
  if (database.empty()) throw UsageError("--database: a folder written by make-database is required");
  if (queries < 1) throw UsageError("--queries: must be >= 1");
  if (count < 2) throw UsageError("--count: must be >= 2");
  if (threads < 0) throw UsageError("--threads: must be >= 0");
  selection.Check();
}

namespace {

// Table I's rows: what a model is with respect to the query's label.
std::string Category(const nlohmann::json& truth, const std::string& label) {
  const std::string cls = truth.value("class", "");
  const std::string role = truth.value("role", "");
  if (cls == label) return "true inliers";
  if (role == "scene") return "scenes";
  if (role == "other-meaning") return "wrong objects";
  return "similar objects";
}

}  // namespace

nlohmann::json BenchSelection(const BenchSelectionOptions& options, std::ostream& out, const std::string& command_line) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const fs::path db = options.database;
  const auto truth = ReadJsonFile(db / "truth.json", "protofind-truth")["models"];
  const auto queries = ReadJsonFile(db / "queries.json", "protofind-queries")["queries"];
  if (!queries.is_array() || queries.empty()) throw InputError((db / "queries.json").string() + ": no queries");
  const LabelSet labels = LabelSet::Default();
  auto source = MakeFolderSource(db, labels);
  const auto records = AllFolderRecords(*source);
  std::map<std::string, ModelRecord> by_uid;
  for (const auto& r : records) by_uid[r.uid] = r;

  const std::size_t nq = std::min<std::size_t>(std::size_t(options.queries), queries.size());
  if (nq < std::size_t(options.queries)) {
    out << "note: the database has " << queries.size() << " queries; running all of them\n";
  }
  std::vector<std::vector<ModelRecord>> results(nq);
  std::set<std::string> needed;
  for (std::size_t q = 0; q < nq; ++q) {
    results[q] = source->Search(queries[q]["query"].get<std::string>(), options.count);
    for (const auto& r : results[q]) needed.insert(r.uid);
  }

  // D2 once per model, in parallel; each model's histogram depends only on the model and seed.
  std::vector<std::string> uids(needed.begin(), needed.end());
  std::vector<D2Histogram> hists(uids.size());
  std::vector<std::string> errors(uids.size());
  const auto limit = LimitThreads(options.threads);
  tbb::parallel_for(std::size_t(0), uids.size(), [&](std::size_t i) {
    const ModelRecord& r = by_uid.at(uids[i]);
    try {
      hists[i] = ComputeD2(LoadMesh(db / r.file_name, RecordLoadOptions(r)).mesh, options.selection.d2);
    } catch (const Error& e) {
      errors[i] = e.what();
    }
  });
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < uids.size(); ++i) index[uids[i]] = i;

  static const std::vector<std::string> kRows = {"true inliers", "wrong objects", "scenes", "similar objects"};
  std::map<std::string, std::pair<int, int>> table;  // row -> (selected as inlier, as outlier)
  nlohmann::json per_query = nlohmann::json::array();
  double tp_all = 0, sel_all = 0, true_all = 0, n_all = 0;
  for (std::size_t q = 0; q < nq; ++q) {
    const std::string query = queries[q]["query"];
    const std::string label = queries[q]["label"];
    std::vector<D2Histogram> h;
    std::vector<std::string> cats;
    for (const auto& r : results[q]) {
      const std::size_t i = index.at(r.uid);
      if (!errors[i].empty()) continue;
      h.push_back(hists[i]);
      cats.push_back(truth.contains(r.uid) ? Category(truth[r.uid], label) : "similar objects");
    }
    const SelectionResult sel = SelectInliers(h, options.selection);
    int tp = 0, selected = 0, trues = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      const bool is_true = cats[i] == "true inliers";
      trues += is_true;
      selected += sel.inlier[i];
      tp += is_true && sel.inlier[i];
      auto& cell = table[cats[i]];
      (sel.inlier[i] ? cell.first : cell.second)++;
    }
    const double precision = selected ? double(tp) / selected : 0.0;
    const double recall = trues ? double(tp) / trues : 0.0;
    const double raw = h.empty() ? 0.0 : double(trues) / double(h.size());
    per_query.push_back({{"query", query}, {"label", label}, {"results", h.size()}, {"true", trues},
                         {"selected", selected}, {"true_selected", tp}, {"raw_precision", raw},
                         {"precision", precision}, {"recall", recall}});
    tp_all += tp;
    sel_all += selected;
    true_all += trues;
    n_all += double(h.size());
  }
  const double precision = sel_all ? tp_all / sel_all : 0.0;
  const double recall = true_all ? tp_all / true_all : 0.0;
  const double raw = n_all ? true_all / n_all : 0.0;

  out << std::fixed << std::setprecision(3);
  out << "per query (first " << options.count << " results):\n";
  out << "  " << std::left << std::setw(26) << "query" << std::right << std::setw(8) << "results" << std::setw(7) << "true"
      << std::setw(9) << "selected" << std::setw(8) << "raw P" << std::setw(8) << "P" << std::setw(8) << "R" << "\n";
  for (const auto& pq : per_query) {
    out << "  " << std::left << std::setw(26) << pq["query"].get<std::string>() << std::right << std::setw(8)
        << pq["results"].get<int>() << std::setw(7) << pq["true"].get<int>() << std::setw(9) << pq["selected"].get<int>()
        << std::setw(8) << pq["raw_precision"].get<double>() << std::setw(8) << pq["precision"].get<double>()
        << std::setw(8) << pq["recall"].get<double>() << "\n";
  }
  out << "\nTable I (after Klank et al. 2009): models by what they are, against what selection made of them\n";
  out << "  " << std::left << std::setw(18) << "" << std::right << std::setw(10) << "inlier" << std::setw(10) << "outlier" << "\n";
  nlohmann::json table_json = nlohmann::json::object();
  for (const auto& row : kRows) {
    const auto cell = table[row];
    out << "  " << std::left << std::setw(18) << row << std::right << std::setw(10) << cell.first << std::setw(10) << cell.second << "\n";
    table_json[row] = {{"inlier", cell.first}, {"outlier", cell.second}};
  }
  out << "\nqueries: " << nq << "   raw precision of the first " << options.count << ": " << raw
      << "   selected: precision " << precision << ", recall " << recall << "\n";

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json report = {{"format", "protofind-bench-selection"}, {"format_version", 1},
                           {"tool_version", kVersion}, {"command_line", command_line},
                           {"database", fs::absolute(db).string()},
                           {"catalog_sha256", Sha256File(db / "catalog.json")},
                           {"options", options.selection.ToJson()},
                           {"queries", nq}, {"raw_precision", raw}, {"precision", precision}, {"recall", recall},
                           {"table_1", table_json}, {"per_query", per_query}, {"seconds", seconds}};
  if (!options.json.empty()) WriteFileAtomic(options.json, JsonText(report, 1));
  return report;
}

}  // namespace protofind
