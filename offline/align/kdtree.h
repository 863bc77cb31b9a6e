#pragma once
// A static k-d tree for exact nearest-neighbour queries, in 3D (points) or 6D (points with
// scaled normals beside them, for correspondences that respect which way a surface faces). Its
// answers equal brute force to the bit: the same point, ties going to the lower index (a test
// checks this).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace protofind {

struct KdHit {
  std::uint32_t index = 0;
  double squared_distance = 0.0;
};

template <int Dim>
class BasicKdTree {
 public:
  using Point = Eigen::Matrix<double, Dim, 1>;
  using Hit = KdHit;
  explicit BasicKdTree(std::vector<Point> points, int leaf_size = 12);

  // The nearest point (lowest index among equally near ones). The tree must not be empty.
  Hit Nearest(const Point& query) const;

  std::size_t size() const { return points_.size(); }
  const std::vector<Point>& points() const { return points_; }

 private:
  static constexpr std::uint8_t kLeaf = 255;
  struct Node {
    double split = 0.0;         // inner: split value (points left have coordinate <= split, right >= split)
    std::uint8_t axis = kLeaf;  // 0..Dim-1 inner, kLeaf leaf
    std::uint32_t begin = 0;    // leaf: range in order_; inner: left child = this + 1
    std::uint32_t end = 0;      // leaf: end of range; inner: right child index
  };
  std::uint32_t Build(std::uint32_t begin, std::uint32_t end, int depth);
  void Search(std::uint32_t node, const Point& q, Hit* best) const;

  std::vector<Point> points_;
  std::vector<std::uint32_t> order_;
  std::vector<Point> leaf_points_;  // points in order_ sequence, for cache-friendly leaves
  std::vector<Node> nodes_;
  int leaf_size_;
};

extern template class BasicKdTree<3>;
extern template class BasicKdTree<6>;
using KdTree = BasicKdTree<3>;
using KdTree6 = BasicKdTree<6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The nearest point by exhaustive search, with the same tie rule; for tests and small sets.
template <int Dim>
KdHit BruteForceNearest(const std::vector<Eigen::Matrix<double, Dim, 1>>& points, const Eigen::Matrix<double, Dim, 1>& query);

}  // namespace protofind
