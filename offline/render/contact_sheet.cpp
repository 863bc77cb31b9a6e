#include "offline/render/contact_sheet.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <map>
#include <algorithm>

#include "common/error.h"
#include "common/files.h"
#include "offline/render/thumbnail.h"

namespace protofind {

void WriteContactSheet(const std::filesystem::path& path, const std::vector<SheetEntry>& entries,
                       int inlier_cluster, const std::string& title) {
  const int tile = 150, label_h = 34, title_h = 36, margin = 6, row_label_w = 110;
  std::map<int, std::vector<const SheetEntry*>> rows;
  for (const auto& e : entries) rows[e.cluster].push_back(&e);
  std::vector<int> order;
  for (const auto& [c, v] : rows) order.push_back(c);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if ((a == inlier_cluster) != (b == inlier_cluster)) return a == inlier_cluster;
    return rows[a].size() > rows[b].size();
  });
  std::size_t cols = 1;
  for (const auto& [c, v] : rows) cols = std::max(cols, v.size());
  const int width = row_label_w + int(cols) * (tile + margin) + margin;
  const int height = title_h + int(rows.size()) * (tile + label_h + margin) + margin;
  cv::Mat sheet(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(sheet, title, {margin, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  int y = title_h;
  for (int c : order) {
    auto& members = rows[c];
    std::sort(members.begin(), members.end(), [](const SheetEntry* a, const SheetEntry* b) {
      return a->distance_to_centre < b->distance_to_centre;
    });
    const bool inlier = c == inlier_cluster;
    const auto joined = std::count_if(members.begin(), members.end(), [](const SheetEntry* e) { return e->inlier; });
    cv::putText(sheet, "cluster " + std::to_string(c), {margin, y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(sheet, inlier ? "INLIERS" : "outliers", {margin, y + 42}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                inlier ? cv::Scalar(0, 140, 0) : cv::Scalar(0, 0, 190), 1, cv::LINE_AA);
    if (!inlier && joined > 0) {
      cv::putText(sheet, std::to_string(joined) + " joined", {margin, y + 64}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 140, 0), 1, cv::LINE_AA);
    }
    int x = row_label_w;
    for (const SheetEntry* e : members) {
      ThumbnailOptions o;
      o.size_px = tile;
      o.colour = e->inlier ? cv::Scalar(150, 200, 150) : cv::Scalar(160, 160, 215);
      const cv::Mat thumb = RenderThumbnail(*e->mesh, o);
      thumb.copyTo(sheet(cv::Rect(x, y, tile, tile)));
      cv::rectangle(sheet, cv::Rect(x, y, tile, tile), e->inlier ? cv::Scalar(0, 150, 0) : cv::Scalar(0, 0, 200), 2);
      std::string name = e->name.substr(0, 22);
      cv::putText(sheet, name, {x + 2, y + tile + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
      char d[32];
      std::snprintf(d, sizeof(d), "d=%.4f", e->distance_to_centre);
      cv::putText(sheet, d, {x + 2, y + tile + 28}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {90, 90, 90}, 1, cv::LINE_AA);
      x += tile + margin;
    }
    y += tile + label_h + margin;
  }
  WritePng(path, sheet);
}

}  // namespace protofind
