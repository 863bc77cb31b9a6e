// calibrate-stereo: a stereo pair's calibration from chessboard pictures, written as OpenCV's
// stereo_calib writes it (intrinsics.yml, extrinsics.yml) for match-online --calib / --stereo-calib.
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "common/cli.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/version.h"
#include "formats/calibration.h"
#include "online/io/frame_source.h"
#include "online/stereo/stereo_calibrate.h"

namespace fs = std::filesystem;
using namespace protofind;

namespace {

struct Options {
  std::string left, right;
  fs::path list, out;
  std::string board = "9x6";
  double square = 0.025;
};

// The image list of OpenCV's stereo_calib (an <imagelist> of left, right, left, right, ...),
// names relative to the list's folder.
void ReadImageList(const fs::path& list, std::vector<fs::path>* left, std::vector<fs::path>* right) {
  const cv::FileStorage fs = OpenFileStorage(list, "OpenCV image list");
  const cv::FileNode n = fs["imagelist"];
  if (n.type() != cv::FileNode::SEQ) throw InputError(list.string() + ": no 'imagelist' sequence");
  std::vector<fs::path> all;
  for (const auto& item : n) all.push_back(list.parent_path() / std::string(item));
  if (all.size() % 2) throw InputError(list.string() + ": the image list has an odd number of names (left, right, left, right, ...)");
  for (std::size_t i = 0; i < all.size(); i += 2) {
    left->push_back(all[i]);
    right->push_back(all[i + 1]);
  }
}

std::vector<fs::path> Images(const std::string& input) {
  std::error_code ec;
  if (fs::is_directory(input, ec)) return ImagesInFolder(input);
  if (fs::is_regular_file(input, ec)) return {input};
  throw InputError(input + ": no such folder or image");
}

int Run(const Options& o) {
  ChessboardOptions board;
  if (std::sscanf(o.board.c_str(), "%dx%d", &board.inner_corners.width, &board.inner_corners.height) != 2) {
    throw UsageError("--board: '" + o.board + "' is not COLSxROWS of inner corners (like 9x6)");
  }
  board.square = o.square;
  std::vector<fs::path> lp, rp;
  if (!o.list.empty()) {
    if (!o.left.empty() || !o.right.empty()) throw UsageError("give either --list or --left/--right");
    ReadImageList(o.list, &lp, &rp);
  } else {
    if (o.left.empty() || o.right.empty()) throw UsageError("give --list, or both --left and --right");
    lp = Images(o.left);
    rp = Images(o.right);
  }
  std::vector<cv::Mat> left, right;
  std::vector<std::string> names;
  CalibrationProvenance made;
  for (std::size_t i = 0; i < lp.size() && i < rp.size(); ++i) {
    for (const auto* p : {&lp[i], &rp[i]}) {
      cv::Mat m = cv::imread(p->string(), cv::IMREAD_GRAYSCALE);
      if (m.empty()) throw InputError(p->string() + ": cannot be read as an image");
      (p == &lp[i] ? left : right).push_back(m);
      made.inputs.push_back(p->filename().string() + " " + Sha256File(*p));
    }
    names.push_back(lp[i].filename().string() + " / " + rp[i].filename().string());
  }
  if (lp.size() != rp.size()) throw InputError("calibrate-stereo: " + std::to_string(lp.size()) + " left images but " + std::to_string(rp.size()) + " right ones");
  const auto r = CalibrateStereo(left, right, names, board);
  std::string used;
  for (int i : r.used_pairs) used += (used.empty() ? "" : ", ") + names[std::size_t(i)];
  made.fields = {{"tool", "calibrate-stereo"}, {"version", kVersion}, {"board", o.board}, {"square", std::to_string(o.square)}, {"pairs_used", used}};
  WriteStereoCalibration(o.out, r, made);
  const double baseline = cv::norm(r.T);
  const nlohmann::json summary = {{"pairs", left.size()}, {"pairs_used", r.used_pairs.size()}, {"rms_left_px", r.rms_left},
                                  {"rms_right_px", r.rms_right}, {"rms_stereo_px", r.rms_stereo}, {"baseline", baseline},
                                  {"intrinsics", (o.out / "intrinsics.yml").string()}, {"extrinsics", (o.out / "extrinsics.yml").string()}};
  std::cout << JsonText(summary) << std::endl;
  PF_LOG_INFO("calibrate-stereo: {} of {} pairs used, RMS {:.3f} px, baseline {:.4f} (unit of --square)", r.used_pairs.size(), left.size(),
              r.rms_stereo, baseline);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Command c{"calibrate-stereo", "calibrate a stereo pair from chessboard pictures", [](CLI::App& app) {
              auto o = std::make_shared<Options>();
              app.add_option("--list", o->list, "OpenCV image list (stereo_calib.xml: left, right, left, right, ...)");
              app.add_option("--left", o->left, "folder (sorted by name) or image of the left camera");
              app.add_option("--right", o->right, "folder (sorted by name) or image of the right camera");
              app.add_option("--board", o->board, "inner corners, COLSxROWS")->capture_default_str();
              app.add_option("--square", o->square, "side of a square; T is written in its unit (give it in metres for --calib-units m)")
                  ->capture_default_str()
                  ->check(CLI::PositiveNumber);
              app.add_option("--out", o->out, "folder for intrinsics.yml and extrinsics.yml")->required();
              return [o] { return Run(*o); };
            }};
  return RunCommandLine("calibrate-stereo", "calibrate-stereo: stereo calibration from chessboard pairs", {c}, argc, argv, true);
}
