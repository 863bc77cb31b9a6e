#pragma once
// Inlier selection (Klank, Zia, Beetz, ICRA 2009, section III-B): D2 shape distribution per
// model, distances between the histograms, k-means, and the largest cluster as the inliers.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "offline/select/d2.h"
#include "offline/select/kmeans.h"

namespace protofind {

struct SelectionOptions {
  D2Options d2;                    // shape distribution
  std::string distance = "chi2";   // l1-pdf, l1-cdf, chi2, bhattacharyya (chi2 separates best on bench-selection)
  int k = 4;                       // clusters (the paper's 4)
  int restarts = 16;               // k-means starts
  std::uint64_t seed = 1;          // k-means seed
  // With k fixed, k-means often splits the true class (and must, when all 12 results are true).
  // So after it, models join the inliers when their distance to the largest cluster's centre is
  // at most `grow` times a typical distance, the `grow_quantile` quantile of all models'
  // distances to that centre (the lower third is an inlier's distance while a third of the
  // results are inliers; the paper's have 60-80%), or at most `join_distance`, an absolute
  // distance below which two D2 histograms are taken for one shape class (tuned for chi2 on
  // generated databases; set it anew for another --distance). grow = join_distance = 0 keeps
  // the paper's plain largest cluster.
  double grow = 4.0;
  double grow_quantile = 1.0 / 3.0;
  double join_distance = 0.008;
  void Check() const;
  nlohmann::json ToJson() const;
};

struct SelectionResult {
  std::vector<int> cluster;                      // per model
  std::vector<double> distance_to_centre;        // per model, by the chosen distance
  std::vector<bool> inlier;                      // per model
  int inlier_cluster = -1;
  std::vector<double> distance_to_inlier_centre;  // per model
  double inlier_radius = 0.0;                     // farthest member of the largest cluster
  std::vector<int> cluster_sizes;
  std::vector<std::vector<double>> distance_matrix;  // model x model
};

// Clusters the histograms and marks the largest cluster (grown as SelectionOptions::grow says). Ties between equally large clusters go
// to the tighter one (smaller mean distance to its centre), then to the one holding the better
// ranked model. Fewer than two models: all are inliers.
SelectionResult SelectInliers(const std::vector<D2Histogram>& histograms, const SelectionOptions& options);

// select-models: reads a model manifest (fetch-models' manifest.json, or its folder), loads the
// models (a model that fails to load is reported and left out), selects, and writes the report
// and optionally the contact sheet.
struct SelectModelsOptions {
  std::filesystem::path models;      // manifest.json or the folder holding it
  std::filesystem::path out;         // selection.json
  std::filesystem::path picture;     // contact sheet PNG; empty: none
  int threads = 0;                   // 0: all cores
  SelectionOptions selection;
  void Check() const;
};

struct SelectModelsSummary {
  std::size_t models = 0, loaded = 0, inliers = 0;
  double seconds = 0.0;
};

SelectModelsSummary SelectModels(const SelectModelsOptions& options, const std::string& command_line);

// Reads a selection.json; InputError naming the file on a foreign or damaged one.
nlohmann::json ReadSelection(const std::filesystem::path& path);

}  // namespace protofind
