#pragma once
// The nearest of a model's views to a camera position seen from the object, without comparing
// every view: a pack of the recall bench holds 16k views at its finest level, and the kept
// detections' refinement (the turns: 32 a round; the rivals: up to eight detections) asks for
// the nearest view a few hundred times a frame.
#include <Eigen/Core>

#include <cmath>
#include <vector>

namespace protofind {

// How far a view (unit direction `view_dir` from the object, log of its eye distance) is from a
// camera position (unit `dir`, `log_distance`): the angle between the directions as the chord
// 2 sin(angle / 2) (monotone in it, and equal to it for near views: no trigonometric call), plus
// the log distance ratio weighted a fifth.
inline float ViewDistance(const Eigen::Vector3f& dir, float log_distance, const Eigen::Vector3f& view_dir, float view_log_distance) {
  const float chord = std::sqrt(std::max(0.f, 2.f - 2.f * dir.dot(view_dir)));
  return chord + 0.2f * std::abs(view_log_distance - log_distance);
}

// A k-d tree over (direction, a fifth of the log distance). The chord and the weighted log ratio
// each bound ViewDistance from below, so whole boxes of views are skipped exactly.
class ViewIndex {
 public:
  ViewIndex() = default;
  ViewIndex(std::vector<Eigen::Vector3f> directions, std::vector<float> log_distances);
  // The view with the smallest ViewDistance, the first of equal ones (as a scan in order would
  // give); -1 when there are none.
  int Nearest(const Eigen::Vector3f& dir, float log_distance) const;
  std::size_t size() const { return dirs_.size(); }

 private:
  struct Node {
    Eigen::Vector4f lo, hi;  // box of the views below: x, y, z of the direction, 0.2 x log distance
    int begin = 0, end = 0;  // into order_
    int left = -1, right = -1;
  };
  int Build(int begin, int end);
  void Search(int node, const Eigen::Vector4f& q, const Eigen::Vector3f& dir, float log_distance, float* best_cost, int* best) const;
  std::vector<Eigen::Vector3f> dirs_;
  std::vector<float> logs_;
  std::vector<Eigen::Vector4f> keys_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

}  // namespace protofind
