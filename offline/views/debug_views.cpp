#include "offline/views/debug_views.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "common/files.h"
#include "common/log.h"
#include "offline/render/thumbnail.h"

namespace protofind {

void WriteDebugViews(const std::filesystem::path& dir, const std::string& model, const EdgeViewRenderer& renderer,
                     const ViewLevel& level, const CameraIntrinsics& camera, const CameraIntrinsics& full, int count) {
  if (count <= 0 || level.views.empty()) return;
  EnsureDirectory(dir);
  std::string safe = model;
  for (char& c : safe) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  }
  const std::size_t n = std::min<std::size_t>(std::size_t(count), level.views.size());
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t v = n == 1 ? 0 : i * (level.views.size() - 1) / (n - 1);
    const Eigen::Isometry3d pose = level.views[v].camera_from_object();
    std::vector<EdgeFeature> hidden;
    const auto kept = renderer.Render(pose, camera, &hidden);
    // Shaded at full resolution, with the level's samples scaled up onto it.
    const auto shade = renderer.Shade(pose, full);
    const double up = double(full.width) / camera.width;
    // The picture is cut to the model (with a margin) and enlarged, so that each edge sample of
    // a coarse level is a dot of its own.
    int x0 = full.width, y0 = full.height, x1 = -1, y1 = -1;
    cv::Mat grey(full.height, full.width, CV_8UC3);
    for (int y = 0; y < full.height; ++y) {
      for (int x = 0; x < full.width; ++x) {
        const float s = shade[std::size_t(y) * std::size_t(full.width) + std::size_t(x)];
        const auto g = static_cast<unsigned char>(s < 0 ? 40 : 70 + 150 * s);
        grey.at<cv::Vec3b>(y, x) = {g, g, g};
        if (s >= 0) {
          x0 = std::min(x0, x);
          y0 = std::min(y0, y);
          x1 = std::max(x1, x);
          y1 = std::max(y1, y);
        }
      }
    }
    if (x1 < 0) x0 = y0 = 0, x1 = full.width - 1, y1 = full.height - 1;
    const int margin = std::max(4, (x1 - x0 + y1 - y0) / 10);
    const cv::Rect box = cv::Rect(x0 - margin, y0 - margin, x1 - x0 + 1 + 2 * margin, y1 - y0 + 1 + 2 * margin) &
                         cv::Rect(0, 0, full.width, full.height);
    const double zoom = 480.0 / std::max(box.width, box.height);
    cv::Mat image;
    cv::resize(grey(box), image, {}, zoom, zoom, cv::INTER_LINEAR);
    auto dot = [&](const EdgeFeature& f, const cv::Scalar& colour) {
      const double fx = (f.pixel.x() + 0.5) * up - 0.5, fy = (f.pixel.y() + 0.5) * up - 0.5;
      const cv::Point c(int(std::lround((fx - box.x + 0.5) * zoom - 0.5)), int(std::lround((fy - box.y + 0.5) * zoom - 0.5)));
      cv::circle(image, c, std::max(2, int(zoom * up / 5)), colour, cv::FILLED);
    };
    for (const auto& f : hidden) dot(f, {40, 40, 230});
    for (const auto& f : kept) dot(f, {60, 220, 60});
    const auto& p = level.views[v];
    const std::string caption = model + " level " + std::to_string(level.level) + " view " + std::to_string(v) + ": lon " +
                                std::to_string(int(std::lround(p.longitude_rad * 180 / M_PI))) + " lat " +
                                std::to_string(int(std::lround(p.latitude_rad * 180 / M_PI))) + " d " + std::to_string(p.distance_m).substr(0, 5) +
                                " m, " + std::to_string(kept.size()) + " kept (green), " + std::to_string(hidden.size()) + " hidden (red)";
    cv::copyMakeBorder(image, image, 28, 0, 0, std::max(0, 640 - image.cols), cv::BORDER_CONSTANT, {0, 0, 0});
    cv::putText(image, caption, {6, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {255, 255, 255}, 1, cv::LINE_AA);
    WritePng(dir / (safe + "_view" + std::to_string(i) + ".png"), image);
  }
  PF_LOG_INFO("{}: {} debug views written to {}", model, n, dir.string());
}

}  // namespace protofind
