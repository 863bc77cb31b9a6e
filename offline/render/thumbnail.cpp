#include "offline/render/thumbnail.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "common/files.h"

namespace protofind {

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) throw OutputError(path.string() + ": cannot encode the picture");
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

cv::Mat RenderThumbnail(const Mesh& mesh, const ThumbnailOptions& o) {
  const int s = o.size_px;
  cv::Mat image(s, s, CV_8UC3, cv::Scalar(245, 245, 245));
  if (mesh.empty()) return image;
  const double az = o.azimuth_deg * M_PI / 180.0, el = o.elevation_deg * M_PI / 180.0;
  const Eigen::Vector3d to_camera(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  const Eigen::Vector3d forward = -to_camera;
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d up = right.cross(forward);
  const AxisBox box = BoundingBox(mesh);
  const Eigen::Vector3d c = o.frame_half_size_m > 0 ? o.frame_center : box.center();
  double extent = o.frame_half_size_m > 0 ? o.frame_half_size_m : 1e-9;
  std::vector<Eigen::Vector3d> p(mesh.vertices.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector3d d = mesh.vertices[i] - c;
    p[i] = {right.dot(d), up.dot(d), forward.dot(d)};
    if (o.frame_half_size_m <= 0) extent = std::max({extent, std::abs(p[i].x()), std::abs(p[i].y())});
  }
  const double scale = 0.45 * s / extent;
  for (auto& q : p) {
    q.x() = 0.5 * s + q.x() * scale;
    q.y() = 0.5 * s - q.y() * scale;
  }
  const Eigen::Vector3d light = (to_camera + Eigen::Vector3d(0.2, 0.3, 0.8)).normalized();
  std::vector<float> depth(std::size_t(s * s), std::numeric_limits<float>::max());
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = p[f[0]];
    const Eigen::Vector3d& b = p[f[1]];
    const Eigen::Vector3d& cc = p[f[2]];
    const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    if (n.norm() <= 0) continue;
    const double shade = 0.3 + 0.7 * std::abs(n.normalized().dot(light));
    const cv::Vec3b colour(cv::saturate_cast<uchar>(o.colour[0] * shade), cv::saturate_cast<uchar>(o.colour[1] * shade),
                           cv::saturate_cast<uchar>(o.colour[2] * shade));
    const double area = (b.x() - a.x()) * (cc.y() - a.y()) - (b.y() - a.y()) * (cc.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), cc.x()}))));
    const int x1 = std::min(s - 1, int(std::ceil(std::max({a.x(), b.x(), cc.x()}))));
    const int y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), cc.y()}))));
    const int y1 = std::min(s - 1, int(std::ceil(std::max({a.y(), b.y(), cc.y()}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w0 = ((b.x() - px) * (cc.y() - py) - (b.y() - py) * (cc.x() - px)) / area;
        const double w1 = ((cc.x() - px) * (a.y() - py) - (cc.y() - py) * (a.x() - px)) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = float(w0 * a.z() + w1 * b.z() + w2 * cc.z());
        float& zb = depth[std::size_t(y * s + x)];
        if (z < zb) {
          zb = z;
          image.at<cv::Vec3b>(y, x) = colour;
        }
      }
    }
  }
  return image;
}

}  // namespace protofind
