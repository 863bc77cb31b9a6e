#include "offline/align/kdtree.h"

#include <algorithm>
#include <limits>
#include <numeric>

#include "common/error.h"

namespace protofind {

template <int Dim>
BasicKdTree<Dim>::BasicKdTree(std::vector<Point> points, int leaf_size) : points_(std::move(points)), leaf_size_(std::max(1, leaf_size)) {
  if (points_.size() >= std::numeric_limits<std::uint32_t>::max()) throw InputError("k-d tree: too many points");
  order_.resize(points_.size());
  std::iota(order_.begin(), order_.end(), 0u);
  if (!points_.empty()) {
    nodes_.reserve(2 * points_.size() / std::size_t(leaf_size_) + 2);
    Build(0, static_cast<std::uint32_t>(points_.size()), 0);
  }
  leaf_points_.resize(points_.size());
  for (std::size_t i = 0; i < order_.size(); ++i) leaf_points_[i] = points_[order_[i]];
}

template <int Dim>
std::uint32_t BasicKdTree<Dim>::Build(std::uint32_t begin, std::uint32_t end, int depth) {
  const auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  if (end - begin <= std::uint32_t(leaf_size_) || depth > 60) {
    nodes_[id].axis = kLeaf;
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  // Split the widest extent at the median.
  Point lo = points_[order_[begin]], hi = lo;
  for (std::uint32_t i = begin; i < end; ++i) {
    lo = lo.cwiseMin(points_[order_[i]]);
    hi = hi.cwiseMax(points_[order_[i]]);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](std::uint32_t a, std::uint32_t b) {
                     const double pa = points_[a][axis], pb = points_[b][axis];
                     return pa < pb || (pa == pb && a < b);
                   });
  nodes_[id].axis = static_cast<std::uint8_t>(axis);
  nodes_[id].split = points_[order_[mid]][axis];
  Build(begin, mid, depth + 1);
  const std::uint32_t right = Build(mid, end, depth + 1);
  nodes_[id].end = right;
  return id;
}

template <int Dim>
void BasicKdTree<Dim>::Search(std::uint32_t id, const Point& q, Hit* best) const {
  const Node& n = nodes_[id];
  if (n.axis == kLeaf) {
    for (std::uint32_t i = n.begin; i < n.end; ++i) {
      const double d = (leaf_points_[i] - q).squaredNorm();
      const std::uint32_t index = order_[i];
      if (d < best->squared_distance || (d == best->squared_distance && index < best->index)) {
        best->squared_distance = d;
        best->index = index;
      }
    }
    return;
  }
  const double diff = q[n.axis] - n.split;
  const std::uint32_t near_child = diff <= 0 ? id + 1 : n.end;
  const std::uint32_t far_child = diff <= 0 ? n.end : id + 1;
  Search(near_child, q, best);
  // Every point on the far side is at least |diff| away; visit it on equality too, for ties.
  const double gap = std::abs(diff);
  if (gap * gap <= best->squared_distance) Search(far_child, q, best);
}

template <int Dim>
KdHit BasicKdTree<Dim>::Nearest(const Point& query) const {
  Hit best;
  best.index = std::numeric_limits<std::uint32_t>::max();
  best.squared_distance = std::numeric_limits<double>::infinity();
  if (!nodes_.empty()) Search(0, query, &best);
  return best;
}

template <int Dim>
KdHit BruteForceNearest(const std::vector<Eigen::Matrix<double, Dim, 1>>& points, const Eigen::Matrix<double, Dim, 1>& query) {
  KdHit best;
  best.index = std::numeric_limits<std::uint32_t>::max();
  best.squared_distance = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d = (points[i] - query).squaredNorm();
    if (d < best.squared_distance) {
      best.squared_distance = d;
      best.index = static_cast<std::uint32_t>(i);
    }
  }
  return best;
}

template class BasicKdTree<3>;
template class BasicKdTree<6>;
template KdHit BruteForceNearest<3>(const std::vector<Eigen::Vector3d>&, const Eigen::Vector3d&);
template KdHit BruteForceNearest<6>(const std::vector<Vector6d>&, const Vector6d&);

}  // namespace protofind
