#pragma once
// Detection files, written by match-online and read by eval:
//  - BOP CSV (the BOP challenge's results format): a header line
//    `scene_id,im_id,obj_id,score,R,t,time`, then one line per detection with R as nine numbers
//    (row-major) and t as three (millimetres) separated by spaces, time in seconds per image.
//  - JSON lines: one object per detection, {"scene_id", "im_id", "obj_id", "score", "R": [9],
//    "t_m": [3] (metres) or "t_mm": [3], "time_s", optional "scale", "label", "model"}.
// Readers check every line and name the file and line number on any problem: a wrong number of
// fields, a non-number, a rotation that is not orthonormal with determinant +1.
#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace protofind {

struct Detection {
  int scene_id = 0, im_id = 0, obj_id = 0;
  double score = 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // camera from model
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();   // camera from model, millimetres
  double time_s = -1;                                // per image; < 0 unknown
  std::optional<double> scale;                       // estimated true size / model size
  int line = 0;                                      // where it was read
};

// By content: a first line starting with "scene_id" is CSV, a '{' starts JSON lines.
std::vector<Detection> ReadDetections(const std::filesystem::path& path);
// Through a temporary name.
void WriteBopCsv(const std::filesystem::path& path, const std::vector<Detection>& detections);
std::string BopCsvLine(const Detection& d);

}  // namespace protofind
