#pragma once
// The 24 rotations of the cube (the proper rotations that map the coordinate axes onto signed
// coordinate axes): the starting orientations of the alignment (Klank et al. 2009, III-C).
#include <Eigen/Core>
#include <array>

namespace protofind {

// Identity first; the order is fixed so that results do not depend on it changing.
const std::array<Eigen::Matrix3d, 24>& CubeRotations();

}  // namespace protofind
