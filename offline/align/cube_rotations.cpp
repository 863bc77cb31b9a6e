#include "offline/align/cube_rotations.h"

#include <Eigen/LU>
#include <algorithm>

namespace protofind {

const std::array<Eigen::Matrix3d, 24>& CubeRotations() {
  static const std::array<Eigen::Matrix3d, 24> kRotations = [] {
    std::array<Eigen::Matrix3d, 24> out;
    std::size_t n = 0;
    std::array<int, 3> perm = {0, 1, 2};
    do {
      for (int signs = 0; signs < 8; ++signs) {
        Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
        for (int row = 0; row < 3; ++row) r(row, perm[std::size_t(row)]) = (signs >> row) & 1 ? -1.0 : 1.0;
        if (r.determinant() > 0) out[n++] = r;
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    return out;
  }();
  return kRotations;
}

}  // namespace protofind
