// Stereo calibration from chessboards, written as stereo_calib files, read back the way
// match-online reads them, and judged by how well rectification puts the corners on one row.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/files.h"
#include "common/random.h"
#include "formats/calibration.h"
#include "online/io/frame_source.h"
#include "online/stereo/rectifier.h"
#include "online/stereo/stereo_calibrate.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

// Row differences of the board's corners in rectified pairs: (median, largest per-pair mean).
std::pair<double, double> RowAgreement(const StereoRectifier& rect, const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right, cv::Size board,
                                       int* pairs_found) {
  std::vector<double> all;
  double worst_mean = 0;
  *pairs_found = 0;
  for (std::size_t i = 0; i < left.size(); ++i) {
    cv::Mat l = left[i].clone(), r = right[i].clone();
    rect.Rectify(&l, &r);
    const auto a = FindChessboard(l, board), b = FindChessboard(r, board);
    if (a.empty() || b.empty()) continue;
    ++*pairs_found;
    double sum = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
      all.push_back(std::abs(a[k].y - b[k].y));
      sum += all.back();
    }
    worst_mean = std::max(worst_mean, sum / double(a.size()));
  }
  if (all.empty()) return {1e9, 1e9};
  std::nth_element(all.begin(), all.begin() + long(all.size() / 2), all.end());
  return {all[all.size() / 2], worst_mean};
}

// A chessboard of `inner` corners, `square_px` pixels a square, with a white margin.
cv::Mat BoardImage(cv::Size inner, int square_px) {
  const int margin = square_px;
  cv::Mat img((inner.height + 1) * square_px + 2 * margin, (inner.width + 1) * square_px + 2 * margin, CV_8U, cv::Scalar(255));
  for (int y = 0; y <= inner.height; ++y)
    for (int x = 0; x <= inner.width; ++x) {
      if ((x + y) % 2 == 0) cv::rectangle(img, cv::Rect(margin + x * square_px, margin + y * square_px, square_px, square_px), cv::Scalar(0), cv::FILLED);
    }
  return img;
}

// Pairs of a board seen by two pinhole cameras (right camera: `R`, `T` from the left), rendered
// through the plane's homography.
void RenderPairs(const cv::Mat& k, const cv::Mat& r_lr, const cv::Mat& t_lr, cv::Size size, int n, std::vector<cv::Mat>* left, std::vector<cv::Mat>* right) {
  const cv::Size inner(9, 6);
  const int sq_px = 40;
  const double square_m = 0.03;
  const cv::Mat board = BoardImage(inner, sq_px);
  Rng rng(11);
  auto u = [](Rng& g) { return g.Uniform(-1, 1); };
  for (int i = 0; i < n; ++i) {
    // Board pose in the left camera: about 0.6 m ahead, tilted up to ~35 degrees.
    cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.6 * u(rng), 0.6 * u(rng), 0.3 * u(rng)), rb;
    cv::Rodrigues(rvec, rb);
    const cv::Mat centre = (cv::Mat_<double>(3, 1) << 0.05 * u(rng), 0.04 * u(rng), 0.6 + 0.1 * u(rng));
    // Board pixel (bx, by) -> board metres (origin at the board's middle) -> camera.
    const double s = square_m / sq_px;
    const cv::Mat to_board = (cv::Mat_<double>(3, 3) << s, 0, -s * board.cols / 2.0, 0, s, -s * board.rows / 2.0, 0, 0, 1);
    for (int cam = 0; cam < 2; ++cam) {
      cv::Mat rc = rb, tc = centre;
      if (cam == 1) {
        rc = r_lr * rb;
        tc = r_lr * centre + t_lr;
      }
      cv::Mat h(3, 3, CV_64F);
      rc.col(0).copyTo(h.col(0));
      rc.col(1).copyTo(h.col(1));
      tc.copyTo(h.col(2));
      h = k * h * to_board;
      cv::Mat img;
      cv::warpPerspective(board, img, h, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(128));
      (cam == 0 ? left : right)->push_back(img);
    }
  }
}

TEST(StereoCalibration, GeneratedPairsGiveTheirBaselineAndRectifyOntoRows) {
  const cv::Size size(640, 480);
  const cv::Mat k = (cv::Mat_<double>(3, 3) << 520, 0, 322, 0, 520, 236, 0, 0, 1);
  cv::Mat r_lr;
  cv::Rodrigues(cv::Mat((cv::Mat_<double>(3, 1) << 0.01, -0.03, 0.005)), r_lr);
  const cv::Mat t_lr = (cv::Mat_<double>(3, 1) << -0.12, 0.002, 0.001);
  std::vector<cv::Mat> left, right;
  RenderPairs(k, r_lr, t_lr, size, 12, &left, &right);
  std::vector<std::string> names(left.size(), "pair");
  ChessboardOptions board;
  board.square = 0.03;
  const auto result = CalibrateStereo(left, right, names, board);
  EXPECT_GE(result.used_pairs.size(), 10u);
  EXPECT_LT(result.rms_stereo, 0.5);
  EXPECT_NEAR(cv::norm(result.T), cv::norm(t_lr), 0.01 * cv::norm(t_lr));
  EXPECT_NEAR(result.M1.at<double>(0, 0), 520, 5);
  testing::TempDir dir;
  WriteStereoCalibration(dir.path(), result, {{{"tool", "test"}}, {"generated"}});
  const auto stereo = ReadStereoCalibration(dir / "intrinsics.yml", dir / "extrinsics.yml", 1.0, {size.width, size.height});
  EXPECT_FALSE(stereo.rectified);
  EXPECT_NEAR(stereo.baseline_m, 0.12, 0.0012);
  const StereoRectifier rect(stereo, size);
  int found = 0;
  const auto [median, worst] = RowAgreement(rect, left, right, board.inner_corners, &found);
  EXPECT_GE(found, 8);
  EXPECT_LT(median, 0.5);
  EXPECT_LT(worst, 0.5);
  // The same calibration as a ROS stereo pair of camera_info files reads the same.
  auto ros = [&](const fs::path& path, const cv::Mat& camera_matrix, const cv::Mat& d, const cv::Mat& r, const cv::Mat& p) {
    auto list = [](const cv::Mat& m) {
      std::string out;
      for (int i = 0; i < int(m.total()); ++i) out += (i ? ", " : "") + std::to_string(m.at<double>(i));
      return out;
    };
    const std::string text = "image_width: 640\nimage_height: 480\ncamera_name: head\ncamera_matrix: {rows: 3, cols: 3, data: [" + list(camera_matrix) +
                             "]}\ndistortion_model: plumb_bob\ndistortion_coefficients: {rows: 1, cols: 5, data: [" + list(d) +
                             "]}\nrectification_matrix: {rows: 3, cols: 3, data: [" + list(r) + "]}\nprojection_matrix: {rows: 3, cols: 4, data: [" + list(p) + "]}\n";
    WriteFileAtomic(path, text);
  };
  ros(dir / "left.yaml", result.M1, result.D1, result.R1, result.P1);
  ros(dir / "right.yaml", result.M2, result.D2, result.R2, result.P2);
  const auto from_ros = ReadStereoCalibration(dir / "left.yaml", dir / "right.yaml", 1.0, {size.width, size.height});
  EXPECT_NEAR(from_ros.baseline_m, stereo.baseline_m, 1e-3 * stereo.baseline_m);
  EXPECT_NEAR(from_ros.rectified_camera().fx, stereo.rectified_camera().fx, 1e-6);
  EXPECT_TRUE(from_ros.R.isApprox(stereo.R, 1e-3)) << from_ros.R << "\n" << stereo.R;
  int found_ros = 0;
  EXPECT_LT(RowAgreement(StereoRectifier(from_ros, size), left, right, board.inner_corners, &found_ros).first, 0.5);
  EXPECT_GE(found_ros, 8);
  // A right camera_info whose P carries no baseline is refused.
  ros(dir / "right0.yaml", result.M2, result.D2, result.R2, result.P1);
  EXPECT_THROW(ReadStereoCalibration(dir / "left.yaml", dir / "right0.yaml", 1.0, {size.width, size.height}), Error);
  // An intrinsics file without an image size whose principal point does not fit the frames.
  {
    cv::FileStorage fs((dir / "other_size.yml").string(), cv::FileStorage::WRITE);
    fs << "M1" << (cv::Mat_<double>(3, 3) << 1040, 0, 644, 0, 1040, 472, 0, 0, 1) << "D1" << cv::Mat::zeros(1, 5, CV_64F) << "M2"
       << (cv::Mat_<double>(3, 3) << 1040, 0, 644, 0, 1040, 472, 0, 0, 1) << "D2" << cv::Mat::zeros(1, 5, CV_64F);
  }
  try {
    ReadStereoCalibration(dir / "other_size.yml", dir / "extrinsics.yml", 1.0, {size.width, size.height});
    ADD_FAILURE() << "a 1280x960 calibration was taken for 640x480 frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another resolution"), std::string::npos) << e.what();
  }
  // Frames of another size than the calibration's are refused, naming both sizes.
  try {
    StereoRectifier wrong(stereo, cv::Size(320, 240));
    ADD_FAILURE() << "a 320x240 rectifier for a 640x480 calibration";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos) << e.what();
  }
  cv::Mat small_l(240, 320, CV_8U), small_r(240, 320, CV_8U);
  EXPECT_THROW(rect.Rectify(&small_l, &small_r), Error);
  // A board of the wrong size is found nowhere: a clear message.
  board.inner_corners = {7, 7};
  try {
    CalibrateStereo(left, right, names, board);
    ADD_FAILURE() << "a 7x7 board was calibrated from 9x6 pictures";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("0 pairs"), std::string::npos) << e.what();
  }
}

TEST(StereoCalibration, RealChessboardPairsRectifyOntoRows) {
  PF_REQUIRE_SHARED_DATA("stereo/stereo-chessboard");
  const fs::path dir = shared_data / "stereo/stereo-chessboard";
  testing::TempDir out;
  // The calibration tool on the real pairs, through OpenCV's image list.
  const auto r = testing::RunCommand(std::string(CALIBRATE_STEREO_BIN) + " --log-level warn --list " + (dir / "stereo_calib.xml").string() +
                                     " --board 9x6 --square 0.025 --out " + out.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto summary = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_GE(summary["pairs_used"].get<int>(), 10) << r.output;
  EXPECT_LT(summary["rms_stereo_px"].get<double>(), 1.0) << r.output;
  // Loaded the way match-online loads --calib / --stereo-calib.
  std::vector<cv::Mat> left, right;
  for (const auto& p : ImagesInFolder(dir)) {
    const std::string name = p.filename().string();
    if (name.rfind("left", 0) == 0 && name.find("intrinsics") == std::string::npos) {
      left.push_back(cv::imread(p.string(), cv::IMREAD_GRAYSCALE));
      right.push_back(cv::imread((dir / ("right" + name.substr(4))).string(), cv::IMREAD_GRAYSCALE));
      ASSERT_FALSE(right.back().empty()) << name;
    }
  }
  ASSERT_GE(left.size(), 10u);
  const cv::Size size = left[0].size();
  const auto stereo = ReadStereoCalibration(out / "intrinsics.yml", out / "extrinsics.yml", 1.0, {size.width, size.height});
  EXPECT_FALSE(stereo.rectified);
  const StereoRectifier rect(stereo, size);
  int found = 0;
  const auto [median, worst] = RowAgreement(rect, left, right, {9, 6}, &found);
  std::printf("real pairs: %d rectified boards, row difference median %.3f px, worst pair mean %.3f px, baseline %.4f m\n", found, median, worst,
              stereo.baseline_m);
  EXPECT_GE(found, 10);
  EXPECT_LT(median, 0.5);
  EXPECT_LT(worst, 0.5);
}

}  // namespace
}  // namespace protofind
