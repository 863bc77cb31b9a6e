#pragma once
// Recovery of known transforms, the alignment's acceptance test: a model's samples are moved by
// a random cube rotation plus up to 25 degrees more, a shift of up to 20% of its size, a scale
// in [0.5, 2] and 1% noise; the alignment must bring them back. Shared by the tests and the
// benchmark.
#include <string>
#include <vector>

#include "common/mesh.h"
#include "offline/align/alignment.h"

namespace protofind {

struct RecoveryTrial {
  double error_ratio = 0;        // mean closest-point distance after alignment, both ways, / diameter
  double correspondence_ratio = 0;  // mean distance of corresponding points / diameter
  double rotation_error_deg = 0;
  double scale_error = 0;        // relative
  double seconds = 0;
  bool success = false;          // error_ratio <= 0.01
};

struct RecoveryOptions {
  double max_extra_rotation_deg = 25.0;
  double max_shift_ratio = 0.2;
  double min_scale = 0.5, max_scale = 2.0;
  double noise_ratio = 0.01;
  AlignOptions align;
};

// One trial on `mesh` with the given seed.
RecoveryTrial RunRecoveryTrial(const Mesh& mesh, std::uint64_t seed, const RecoveryOptions& options = {});

}  // namespace protofind
