#include "online/belief/hypotheses.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace protofind {

namespace {

double OverlapOfSmaller(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double smaller = std::min(a.area(), b.area());
  return smaller > 0 ? inter / smaller : 0.0;
}

bool Agree(const ObjectDetection& a, const ObjectDetection& b, double focal_px, const BeliefOptions& o) {
  if (a.label != b.label || a.model == b.model) return false;
  if (OverlapOfSmaller(a.box, b.box) < o.min_overlap) return false;
  const double za = a.t_m.z(), zb = b.t_m.z();
  if (!(za > 0 && zb > 0)) return false;
  if (a.metric && b.metric) {
    // Across the line of sight within a share of the object's size; along it within the larger
    // of that and a share of the distance (each model's stereo scale, and so its depth, is
    // measured on its own edges: on the demo's mug they spread over 0.84-0.94 m).
    const double size = std::max(std::hypot(a.box.width, a.box.height) * za, std::hypot(b.box.width, b.box.height) * zb) / focal_px;
    const Eigen::Vector3d sight = (a.t_m + b.t_m).normalized(), d = a.t_m - b.t_m;
    const double along = d.dot(sight), across = (d - along * sight).norm();
    const double distance = 0.5 * (a.t_m.norm() + b.t_m.norm());
    return across <= o.metric_tolerance * size && std::abs(along) <= std::max(o.metric_tolerance * size, o.metric_depth_tolerance * distance);
  }
  const double ratio = std::max(a.t_m.norm(), b.t_m.norm()) / std::min(a.t_m.norm(), b.t_m.norm());
  return ratio <= o.max_distance_ratio;
}

}  // namespace

BeliefResult GroupHypotheses(const std::vector<ObjectDetection>& dets, const std::map<int, std::string>& model_labels, double focal_px,
                             const BeliefOptions& o) {
  BeliefResult out;
  std::map<std::string, int> models_of;
  for (const auto& [model, label] : model_labels) models_of[label]++;
  // Strongest detections first (ties by input order): each joins the first hypothesis whose
  // members it all agrees with and whose model set lacks it, or starts a new one.
  std::vector<int> order(dets.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return dets[std::size_t(a)].score > dets[std::size_t(b)].score; });
  std::vector<Hypothesis> hyps;
  for (int i : order) {
    const ObjectDetection& d = dets[std::size_t(i)];
    Hypothesis* joined = nullptr;
    for (auto& h : hyps) {
      bool ok = h.label == d.label && d.score >= o.min_relative_score * dets[std::size_t(h.detections.front())].score;
      for (int j : h.detections) ok = ok && Agree(d, dets[std::size_t(j)], focal_px, o);
      if (ok) {
        joined = &h;
        break;
      }
    }
    if (joined) {
      joined->detections.push_back(i);
    } else {
      Hypothesis h;
      h.label = d.label;
      h.box = d.box;
      h.detections.push_back(i);
      hyps.push_back(std::move(h));
    }
  }
  for (auto& h : hyps) {
    double sum = 0, wsum = 0;
    bool any_metric = false;
    for (int j : h.detections) any_metric = any_metric || dets[std::size_t(j)].metric;
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (int j : h.detections) {
      const auto& d = dets[std::size_t(j)];
      sum += d.score;
      if (d.metric != any_metric) continue;
      t += d.score * d.t_m;
      wsum += d.score;
    }
    h.t_m = wsum > 0 ? Eigen::Vector3d(t / wsum) : dets[std::size_t(h.detections.front())].t_m;
    const int n = std::max(1, models_of.count(h.label) ? models_of[h.label] : int(h.detections.size()));
    h.belief = sum / double(std::max(n, int(h.detections.size())));
  }
  std::stable_sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) { return a.belief > b.belief; });
  out.hypotheses = std::move(hyps);
  for (std::size_t i = 0; i < out.hypotheses.size(); ++i) out.chosen.emplace(out.hypotheses[i].label, int(i));
  for (const auto& [model, label] : model_labels) out.model_supports[model] = false;
  for (const auto& [label, hi] : out.chosen) {
    for (int j : out.hypotheses[std::size_t(hi)].detections) out.model_supports[dets[std::size_t(j)].model] = true;
  }
  return out;
}

}  // namespace protofind
