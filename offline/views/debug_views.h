#pragma once
// --debug-dir: pictures of a sample of views, so that a person can check the edge views by eye:
// the model shaded (ray cast), the kept edge samples in green and the samples that hidden-part
// removal dropped in red.
#include <filesystem>
#include <string>

#include "offline/views/edge_views.h"
#include "offline/views/view_sampling.h"

namespace protofind {

// Writes `count` views of `level`, spread evenly over it, as <dir>/<model>_view<i>.png.
// `renderer` holds the model in the frame the level's poses are in; `camera` is the level's,
// `full` the full-resolution one the shading is drawn with.
void WriteDebugViews(const std::filesystem::path& dir, const std::string& model, const EdgeViewRenderer& renderer,
                     const ViewLevel& level, const CameraIntrinsics& camera, const CameraIntrinsics& full, int count);

}  // namespace protofind
