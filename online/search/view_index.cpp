#include "online/search/view_index.h"

#include <algorithm>
#include <stdexcept>

namespace protofind {
namespace {

constexpr int kLeafViews = 8;
// ViewDistance's chord comes from a float dot product: near 0 it can fall short of the
// directions' Euclidean distance, which the boxes bound, by a few 1e-4. Boxes are skipped only
// beyond this margin.
constexpr float kBoundSlack = 1e-3f;

float LowerBound(const Eigen::Vector4f& lo, const Eigen::Vector4f& hi, const Eigen::Vector4f& q) {
  const Eigen::Vector4f gap = (lo - q).cwiseMax(q - hi).cwiseMax(0.f);
  return gap.head<3>().norm() + gap[3];
}

}  // namespace

ViewIndex::ViewIndex(std::vector<Eigen::Vector3f> directions, std::vector<float> log_distances)
    : dirs_(std::move(directions)), logs_(std::move(log_distances)) {
  if (dirs_.size() != logs_.size()) throw std::invalid_argument("ViewIndex: as many directions as distances");
  for (std::size_t i = 0; i < dirs_.size(); ++i) {
    keys_.emplace_back(dirs_[i].x(), dirs_[i].y(), dirs_[i].z(), 0.2f * logs_[i]);
    order_.push_back(int(i));
  }
  if (!order_.empty()) Build(0, int(order_.size()));
}

int ViewIndex::Build(int begin, int end) {
  Node node;
  node.begin = begin;
  node.end = end;
  node.lo = node.hi = keys_[std::size_t(order_[std::size_t(begin)])];
  for (int i = begin + 1; i < end; ++i) {
    node.lo = node.lo.cwiseMin(keys_[std::size_t(order_[std::size_t(i)])]);
    node.hi = node.hi.cwiseMax(keys_[std::size_t(order_[std::size_t(i)])]);
  }
  const int at = int(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= kLeafViews) return at;
  int axis = 0;
  (node.hi - node.lo).maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int a, int b) {
    const float ka = keys_[std::size_t(a)][axis], kb = keys_[std::size_t(b)][axis];
    return ka < kb || (ka == kb && a < b);
  });
  const int left = Build(begin, mid);
  const int right = Build(mid, end);
  nodes_[std::size_t(at)].left = left;
  nodes_[std::size_t(at)].right = right;
  return at;
}

void ViewIndex::Search(int index, const Eigen::Vector4f& q, const Eigen::Vector3f& dir, float log_distance, float* best_cost, int* best) const {
  const Node& node = nodes_[std::size_t(index)];
  if (LowerBound(node.lo, node.hi, q) > *best_cost + kBoundSlack) return;
  if (node.left < 0) {
    for (int i = node.begin; i < node.end; ++i) {
      const int v = order_[std::size_t(i)];
      const float cost = ViewDistance(dir, log_distance, dirs_[std::size_t(v)], logs_[std::size_t(v)]);
      if (cost < *best_cost || (cost == *best_cost && v < *best)) {
        *best_cost = cost;
        *best = v;
      }
    }
    return;
  }
  const Node& l = nodes_[std::size_t(node.left)];
  const Node& r = nodes_[std::size_t(node.right)];
  const bool left_first = LowerBound(l.lo, l.hi, q) <= LowerBound(r.lo, r.hi, q);
  Search(left_first ? node.left : node.right, q, dir, log_distance, best_cost, best);
  Search(left_first ? node.right : node.left, q, dir, log_distance, best_cost, best);
}

int ViewIndex::Nearest(const Eigen::Vector3f& dir, float log_distance) const {
  if (nodes_.empty()) return -1;
  float best_cost = 1e30f;
  int best = -1;
  Search(0, Eigen::Vector4f(dir.x(), dir.y(), dir.z(), 0.2f * log_distance), dir, log_distance, &best_cost, &best);
  return best;
}

}  // namespace protofind
