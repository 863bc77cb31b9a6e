#pragma once
// Multi-model belief (Klank et al. ICRA 2009, Table V): every model of a query (inliers and
// morphs) is searched, and detections of different models that agree on one object are grouped
// into one object hypothesis (of detections scoring at least min_relative_score of its best
// member's). Two detections agree when they are of the same query (label),
// their image boxes overlap, and their 3D positions are consistent: within a share of the object's
// size when both are metric (stereo), or at distances whose ratio a size difference between the
// models can explain when either is monocular. The belief of a hypothesis is the summed score of
// its supporting models over the number of the query's models: 1 when every model finds the
// object with a perfect score. A model that supports none of the chosen hypotheses (the best of
// each query) is a likely outlier of the selection.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <map>
#include <string>
#include <vector>

namespace protofind {

struct ObjectDetection {
  int model = 0;              // global model index
  std::string label;          // the query the model belongs to
  double score = 0;
  cv::Rect2d box;             // image box of the matched edges
  Eigen::Vector3d t_m = Eigen::Vector3d::Zero();  // object centre in the camera frame
  bool metric = false;        // t_m from stereo (true size) or monocular (model's size)
};

struct Hypothesis {
  std::string label;
  double belief = 0;
  std::vector<int> detections;  // indices into the input, strongest first, one per model
  Eigen::Vector3d t_m = Eigen::Vector3d::Zero();  // score-weighted mean (metric members when there are)
  cv::Rect2d box;               // of the strongest member
};

struct BeliefOptions {
  double min_overlap = 0.3;           // intersection over the smaller box
  double metric_tolerance = 0.3;      // of the object's size (its box at its depth), between metric positions across the line of sight
  double metric_depth_tolerance = 0.08;  // of the distance, between metric positions along it (stereo scales of models differ by that much)
  double max_distance_ratio = 1.35;   // between monocular distances (models differ in size by up to this)
  // A detection joins a hypothesis only at this share of its strongest member's score at least:
  // models of the object score alike there (on the demo's mug every member 0.80 of the best or
  // more), and one that explains it far worse is another shape fitting a part (a bowl at a
  // pitcher: 0.725 of the pitcher models' 0.98 when the score counted from 7 in full). With the
  // score counting gradients from 10 only (before kDefaultScoreContrast) those were 0.75 and 0.63,
  // and this 0.7.
  double min_relative_score = 0.75;
};

struct BeliefResult {
  std::vector<Hypothesis> hypotheses;     // best first
  std::map<std::string, int> chosen;      // label -> index of its best hypothesis
  std::map<int, bool> model_supports;     // model -> supports its query's chosen hypothesis
};

// `model_labels`: every searched model's query (detected or not): it gives each query's number
// of models and marks the models without detections. `focal_px` turns boxes into sizes.
BeliefResult GroupHypotheses(const std::vector<ObjectDetection>& detections, const std::map<int, std::string>& model_labels, double focal_px,
                             const BeliefOptions& options = {});

}  // namespace protofind
