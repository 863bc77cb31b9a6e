#pragma once
// A small z-buffered software rasteriser for pictures of meshes (contact sheets, side-by-sides):
// no window, no GPU, same pixels on every machine.
#include <opencv2/core.hpp>

#include <filesystem>

#include "common/mesh.h"

namespace protofind {

struct ThumbnailOptions {
  int size_px = 160;                  // square picture
  double azimuth_deg = -35.0;         // camera direction around the z axis
  double elevation_deg = 25.0;        // above the xy-plane
  cv::Scalar colour = {200, 170, 120};  // BGR of the surface
  // Framing: 0 fits each mesh on its own; > 0 shows `frame_half_size_m` around `frame_center`,
  // so that several pictures share one scale (side-by-sides).
  double frame_half_size_m = 0.0;
  Eigen::Vector3d frame_center = Eigen::Vector3d::Zero();
};

// Writes a picture (8 or 16 bit) as PNG through a temporary name; OutputError naming the path.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);

// A shaded, orthographic picture of the whole mesh, fitted to the frame (BGR, 8 bit).
cv::Mat RenderThumbnail(const Mesh& mesh, const ThumbnailOptions& options = {});

}  // namespace protofind
