#include "online/stereo/stereo_calibrate.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/files.h"

namespace protofind {

std::vector<cv::Point2f> FindChessboard(const cv::Mat& image, cv::Size inner) {
  cv::Mat grey;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else grey = image;
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(grey, inner, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) return {};
  cv::cornerSubPix(grey, corners, {11, 11}, {-1, -1}, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-3));
  return corners;
}

StereoCalibrationResult CalibrateStereo(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right, const std::vector<std::string>& names,
                                        const ChessboardOptions& o) {
  if (left.size() != right.size()) throw InputError("calibrate-stereo: " + std::to_string(left.size()) + " left images but " + std::to_string(right.size()) + " right ones");
  if (!(o.square > 0) || o.inner_corners.width < 2 || o.inner_corners.height < 2) throw UsageError("calibrate-stereo: the board needs at least 2x2 inner corners and a positive square size");
  StereoCalibrationResult r;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> pl, pr;
  std::vector<cv::Point3f> board;
  for (int y = 0; y < o.inner_corners.height; ++y)
    for (int x = 0; x < o.inner_corners.width; ++x) board.emplace_back(float(x * o.square), float(y * o.square), 0.f);
  for (std::size_t i = 0; i < left.size(); ++i) {
    if (left[i].size() != right[i].size()) throw InputError(names[i] + ": the left and right images differ in size");
    if (r.image_size.area() == 0) r.image_size = left[i].size();
    if (left[i].size() != r.image_size) throw InputError(names[i] + ": the images are not all of one size");
    auto a = FindChessboard(left[i], o.inner_corners), b = FindChessboard(right[i], o.inner_corners);
    if (a.empty() || b.empty()) continue;
    object.push_back(board);
    pl.push_back(std::move(a));
    pr.push_back(std::move(b));
    r.used_pairs.push_back(int(i));
  }
  if (object.size() < 3) {
    throw InputError("calibrate-stereo: the " + std::to_string(o.inner_corners.width) + "x" + std::to_string(o.inner_corners.height) +
                     " board was found in both images of " + std::to_string(object.size()) + " pairs of " + std::to_string(left.size()) +
                     "; at least 3 are needed (check --board)");
  }
  std::vector<cv::Mat> rv, tv;
  const int flags = cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3;
  r.M1 = cv::initCameraMatrix2D(object, pl, r.image_size);
  r.M2 = cv::initCameraMatrix2D(object, pr, r.image_size);
  r.rms_left = cv::calibrateCamera(object, pl, r.image_size, r.M1, r.D1, rv, tv, flags | cv::CALIB_USE_INTRINSIC_GUESS);
  r.rms_right = cv::calibrateCamera(object, pr, r.image_size, r.M2, r.D2, rv, tv, flags | cv::CALIB_USE_INTRINSIC_GUESS);
  r.rms_stereo = cv::stereoCalibrate(object, pl, pr, r.M1, r.D1, r.M2, r.D2, r.image_size, r.R, r.T, r.E, r.F, flags | cv::CALIB_USE_INTRINSIC_GUESS,
                                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-6));
  cv::stereoRectify(r.M1, r.D1, r.M2, r.D2, r.image_size, r.R, r.T, r.R1, r.R2, r.P1, r.P2, r.Q, cv::CALIB_ZERO_DISPARITY, 0, r.image_size);
  return r;
}

void WriteStereoCalibration(const std::filesystem::path& dir, const StereoCalibrationResult& r, const CalibrationProvenance& provenance) {
  EnsureDirectory(dir);
  auto write = [&](const std::string& name, auto&& fill) {
    cv::FileStorage fs(name, cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "image_width" << r.image_size.width << "image_height" << r.image_size.height;
    fill(fs);
    fs << "made_by" << "{";
    for (const auto& [k, v] : provenance.fields) fs << k << v;
    fs << "inputs" << "[";
    for (const auto& i : provenance.inputs) fs << i;
    fs << "]" << "}";
    WriteFileAtomic(dir / name, fs.releaseAndGetString());
  };
  write("intrinsics.yml", [&](cv::FileStorage& fs) {
    fs << "M1" << r.M1 << "D1" << r.D1 << "M2" << r.M2 << "D2" << r.D2 << "rms_left_px" << r.rms_left << "rms_right_px" << r.rms_right;
  });
  write("extrinsics.yml", [&](cv::FileStorage& fs) {
    fs << "R" << r.R << "T" << r.T << "R1" << r.R1 << "R2" << r.R2 << "P1" << r.P1 << "P2" << r.P2 << "Q" << r.Q << "rms_stereo_px" << r.rms_stereo;
  });
}

}  // namespace protofind
