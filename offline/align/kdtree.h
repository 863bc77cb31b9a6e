#pragma once
// A static 3D k-d tree for exact nearest-neighbour queries. Its answers equal brute force to the
// bit: the same point, ties going to the lower index (a test checks this).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace protofind {

class KdTree {
 public:
  explicit KdTree(std::vector<Eigen::Vector3d> points, int leaf_size = 12);

  struct Hit {
    std::uint32_t index = 0;
    double squared_distance = 0.0;
  };
  // The nearest point (lowest index among equally near ones). The tree must not be empty.
  Hit Nearest(const Eigen::Vector3d& query) const;

  std::size_t size() const { return points_.size(); }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }

 private:
  struct Node {
    double split = 0.0;       // inner: split value (points left have coordinate <= split, right >= split)
    std::uint8_t axis = 3;    // 0..2 inner, 3 leaf
    std::uint32_t begin = 0;  // leaf: range in order_; inner: left child = this + 1
    std::uint32_t end = 0;    // leaf: end of range; inner: right child index
  };
  std::uint32_t Build(std::uint32_t begin, std::uint32_t end, int depth);
  void Search(std::uint32_t node, const Eigen::Vector3d& q, Hit* best) const;

  std::vector<Eigen::Vector3d> points_;
  std::vector<std::uint32_t> order_;
  std::vector<Eigen::Vector3d> leaf_points_;  // points in order_ sequence, for cache-friendly leaves
  std::vector<Node> nodes_;
  int leaf_size_;
};

// The nearest point by exhaustive search, with the same tie rule; for tests and small sets.
KdTree::Hit BruteForceNearest(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& query);

}  // namespace protofind
