#pragma once
// Stereo calibration from chessboard pairs with OpenCV, written as the files that OpenCV's
// stereo_calib sample writes (intrinsics.yml: M1 D1 M2 D2; extrinsics.yml: R T R1 R2 P1 P2 Q),
// which match-online reads with --calib / --stereo-calib. Each camera is calibrated on its own
// first (cv::calibrateCamera), then the pair (cv::stereoCalibrate starting from those), then
// rectified (cv::stereoRectify, zero disparity at the principal points, alpha 0: only valid pixels).
#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace protofind {

struct ChessboardOptions {
  cv::Size inner_corners{9, 6};  // columns x rows of inner corners
  double square = 0.025;         // side of a square, in the unit T is to be written in
};

struct StereoCalibrationResult {
  cv::Size image_size;
  cv::Mat M1, D1, M2, D2, R, T, E, F, R1, R2, P1, P2, Q;
  double rms_left = 0, rms_right = 0, rms_stereo = 0;  // reprojection errors, pixels
  std::vector<int> used_pairs;                          // indices of the pairs whose boards were found in both images
};

// Corners of the board in one image, refined to subpixel; empty when the board is not found.
std::vector<cv::Point2f> FindChessboard(const cv::Mat& image, cv::Size inner_corners);

// InputError when fewer than 3 pairs show the board in both images, or the images differ in size.
// `names` label the pairs in messages.
StereoCalibrationResult CalibrateStereo(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right, const std::vector<std::string>& names,
                                        const ChessboardOptions& options);

// intrinsics.yml and extrinsics.yml in `dir` (each written to a temporary name and renamed),
// with image_width / image_height and a record of how they were made: a `made_by` map of the
// `provenance` fields and the `inputs` (one "file sha256" string each).
struct CalibrationProvenance {
  std::vector<std::pair<std::string, std::string>> fields;
  std::vector<std::string> inputs;
};
void WriteStereoCalibration(const std::filesystem::path& dir, const StereoCalibrationResult& result, const CalibrationProvenance& provenance);

}  // namespace protofind
