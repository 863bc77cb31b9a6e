// match-online as a program: a generated model through build-views and render-scenes, then
// matched and evaluated; and every bad-input path giving a clear message and exit code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <Eigen/Core>

#include <opencv2/core/persistence.hpp>

#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/random.h"
#include "formats/mesh_io.h"
#include "offline/database/kitchen.h"
#include "online/refine/match_refinement.h"
#include "distortion_util.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

const char* kRange = R"(longitude_min_deg: -60
longitude_max_deg: 60
latitude_min_deg: 25
latitude_max_deg: 50
roll_min_deg: -5
roll_max_deg: 5
distance_min_m: 0.45
distance_max_m: 0.6
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
)";

struct Data {
  testing::TempDir dir;
  std::string pf = testing::Protofind() + " --log-level warn ";
  std::string mo = std::string(MATCH_ONLINE_BIN) + " --log-level warn ";
  Data() {
    Rng rng(4);
    WriteMesh(dir / "pitcher.ply", kitchen::Build("pitcher", rng, 3));
    const nlohmann::json manifest = {{"format", "protofind-models"}, {"format_version", 1}, {"label", "pitcher"},
                                     {"models", {{{"uid", "p"}, {"name", "pitcher"}, {"file", "pitcher.ply"}}}}};
    WriteFileAtomic(dir / "manifest.json", manifest.dump());
    WriteFileAtomic(dir / "range.yaml", kRange);
    auto r = testing::RunCommand(pf + "build-views --models " + (dir / "manifest.json").string() + " --pose-range " + (dir / "range.yaml").string() +
                                 " --out " + (dir / "pack.h5").string() + " --finest-level 2 --max-views-per-level 20000");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    r = testing::RunCommand(pf + "render-scenes --models " + (dir / "manifest.json").string() + " --pose-range " + (dir / "range.yaml").string() +
                            " --out " + (dir / "bop").string() + " --frames 4 --clutter 2 --scale-range 1 1 --max-offset 0.15");
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
  // The pose range with the object farther (0.56-0.64 m): where an object 20% larger than its
  // model stands when the monocular match puts it at the pack's nearest views (0.45 m x 1.2).
  fs::path FarRange() const {
    std::string range = kRange;
    range.replace(range.find("distance_min_m: 0.45"), 20, "distance_min_m: 0.56");
    range.replace(range.find("distance_max_m: 0.6"), 19, "distance_max_m: 0.64");
    WriteFileAtomic(dir / "far.yaml", range);
    return dir / "far.yaml";
  }
  std::string Args(const std::string& pack, const std::string& calib, const std::string& input) const {
    return mo + "--packs " + pack + " --calib " + calib + " --input " + input;
  }
};

// Built once for both tests.
Data& Shared() {
  static Data d;
  return d;
}

// Every JSON line of a match-online run, by its type.
std::vector<nlohmann::json> Lines(const std::string& output, const std::string& type) {
  std::vector<nlohmann::json> out;
  std::istringstream in(output);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    auto j = nlohmann::json::parse(line);
    if (j["type"] == type) out.push_back(std::move(j));
  }
  return out;
}

// The detection lines and then the frame lines of a run's output, without their times: what
// must be the same whatever the thread count.
std::vector<nlohmann::json> LinesWithoutTimes(const std::string& output) {
  auto lines = Lines(output, "detection");
  for (auto& j : Lines(output, "frame")) lines.push_back(j);
  for (auto& j : lines) j.erase("time_s");
  return lines;
}

// A run of `args` that fails with exit code `code` and a message holding `needle`.
void ExpectFails(const std::string& args, int code, const std::string& needle) {
  const auto r = testing::RunCommand(args);
  EXPECT_EQ(r.exit_code, code) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << args << "\n" << r.output;
}

TEST(MatchOnline, FindsRenderedObjectsAndWritesJsonLinesBopAndOverlays) {
  Data& d = Shared();
  const std::string images = (d.dir / "bop/test/000001/rgb").string();
  const auto r = testing::RunCommand(d.Args((d.dir / "pack.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), images) + " --bop " +
                                     (d.dir / "det.csv").string() + " --overlay " + (d.dir / "overlay").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  int lines = 0;
  std::istringstream in(r.output);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line);
    if (j["type"] != "detection") continue;
    EXPECT_EQ(j["label"], "pitcher");
    EXPECT_EQ(j["R"].size(), 9u);
    EXPECT_GT(j["t_m"][2].get<double>(), 0.3);
    // Matches a little under --min-refined-score (0.6) go on to the up-axis turns; the
    // threshold holds after them.
    EXPECT_GE(j["score"].get<double>(), 0.6) << line;
    EXPECT_GE(j["place_score"].get<double>(), kDefaultMinPlaceScore) << line;
    lines++;
  }
  EXPECT_GE(lines, 3) << r.output;
  // How the run was made: its first line, and beside the BOP file and in the overlay folder.
  std::string first;
  for (std::istringstream all(r.output); std::getline(all, first) && (first.empty() || first[0] != '{');) {
  }
  const auto run = nlohmann::json::parse(first);
  EXPECT_EQ(run["type"], "run");
  EXPECT_EQ(run["tool"], "match-online");
  EXPECT_FALSE(run["tool_version"].get<std::string>().empty());
  EXPECT_EQ(run["options"]["bop"], (d.dir / "det.csv").string());
  EXPECT_EQ(run["options"]["place_views"], 16);
  EXPECT_EQ(run["options"]["min_place_score"], kDefaultMinPlaceScore);
  ASSERT_EQ(run["inputs"].size(), 2u);
  EXPECT_EQ(run["inputs"][0]["role"], "pack");
  EXPECT_EQ(run["inputs"][0]["sha256"], Sha256File(d.dir / "pack.h5"));
  EXPECT_EQ(run["inputs"][1]["sha256"], Sha256File(d.dir / "bop/calibration/camera.yml"));
  nlohmann::json record = run;
  record.erase("type");
  EXPECT_EQ(ReadJsonFile(d.dir / "det.csv.made_with.json"), record);
  EXPECT_EQ(ReadJsonFile(d.dir / "overlay/made_with.json"), record);
  // Without the turns: the same threshold, and the flag is accepted.
  const auto plain = testing::RunCommand(d.Args((d.dir / "pack.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), images) +
                                         " --no-up-turns");
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  const auto plain_detections = Lines(plain.output, "detection");
  for (const auto& j : plain_detections) EXPECT_GE(j["score"].get<double>(), 0.6) << j.dump();
  EXPECT_GE(plain_detections.size(), 1u) << plain.output;
  EXPECT_TRUE(fs::exists(d.dir / "overlay/000000_overlay.png"));
  const auto e = testing::RunCommand(d.pf + "eval --gt " + (d.dir / "bop").string() + " --detections " + (d.dir / "det.csv").string() + " --json " +
                                     (d.dir / "eval.json").string());
  ASSERT_EQ(e.exit_code, 0) << e.output;
  const auto report = ReadJsonFile(d.dir / "eval.json");
  // Before refinement the pose is coarse; the object must be found where it is in the image.
  EXPECT_GE(report["overall"]["ar_mspd"].get<double>(), 0.3) << e.output;
}

TEST(MatchOnline, BadInputGivesClearMessages) {
  Data& d = Shared();
  const std::string pack = (d.dir / "pack.h5").string(), calib = (d.dir / "bop/calibration/camera.yml").string();
  const std::string image = (d.dir / "bop/test/000001/rgb/000000.png").string();
  // A damaged pack.
  std::string bytes = ReadFileBytes(pack);
  WriteFileAtomic(d.dir / "cut.h5", bytes.substr(0, bytes.size() / 3));
  ExpectFails(d.Args((d.dir / "cut.h5").string(), calib, image), 3, "cut.h5");
  // A calibration for another camera, and one missing its matrix.
  {
    cv::FileStorage fs((d.dir / "other.yml").string(), cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << (cv::Mat_<double>(3, 3) << 600, 0, 320, 0, 600, 240, 0, 0, 1);
  }
  ExpectFails(d.Args(pack, (d.dir / "other.yml").string(), image), 3, "rebuild the pack for this camera");
  WriteFileAtomic(d.dir / "empty.yml", "%YAML:1.0\nimage_width: 640\n");
  ExpectFails(d.Args(pack, (d.dir / "empty.yml").string(), image), 3, "no camera matrix");
  WriteFileAtomic(d.dir / "ros.yaml", "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [525, 0, 319.5, 0, 525]}\n");
  ExpectFails(d.Args(pack, (d.dir / "ros.yaml").string(), image), 3, "camera_matrix.data");
  // Malformed fields (OpenCV asserts on them): a matrix whose data is short of rows x cols, a
  // size that is a sequence, a file whose root is a sequence, a ROS matrix that is a number.
  WriteFileAtomic(d.dir / "short.yml",
                  "%YAML:1.0\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 525., 0. ]\n");
  ExpectFails(d.Args(pack, (d.dir / "short.yml").string(), image), 3, "field 'camera_matrix' cannot be read");
  WriteFileAtomic(d.dir / "width.yml", "%YAML:1.0\nimage_width: [ 1, 2 ]\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                                       "   data: [ 525., 0., 319.5, 0., 525., 239.5, 0., 0., 1. ]\n");
  ExpectFails(d.Args(pack, (d.dir / "width.yml").string(), image), 3, "width.yml");
  WriteFileAtomic(d.dir / "list.yml", "%YAML:1.0\n- 1\n- 2\n");
  ExpectFails(d.Args(pack, (d.dir / "list.yml").string(), image), 3, "holds no named fields");
  WriteFileAtomic(d.dir / "ros_scalar.yaml", "image_width: 640\nimage_height: 480\ncamera_matrix: 525\n");
  ExpectFails(d.Args(pack, (d.dir / "ros_scalar.yaml").string(), image), 3, "camera_matrix.data");
  // A ROS camera_info file that is right works.
  WriteFileAtomic(d.dir / "ros_ok.yaml",
                  "image_width: 640\nimage_height: 480\ncamera_name: head\ncamera_matrix: {rows: 3, cols: 3, data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]}\n"
                  "distortion_model: plumb_bob\ndistortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n");
  ExpectFails(d.Args(pack, (d.dir / "ros_ok.yaml").string(), image), 0, "\"label\"");
  // A frame whose file name is not UTF-8 (Latin-1 "caf\xe9.png"): matched, its name written with
  // U+FFFD for the byte (JSON holds UTF-8 only; the run used to end there with an internal error).
  fs::create_directories(d.dir / "latin");
  fs::copy_file(image, d.dir / "latin" / "caf\xe9.png", fs::copy_options::overwrite_existing);
  ExpectFails(d.Args(pack, calib, (d.dir / "latin").string()), 0, "caf\xef\xbf\xbd.png");
  // Frames that cannot be read, or are of another size.
  WriteFileAtomic(d.dir / "frames/000000.png", "not a png");
  ExpectFails(d.Args(pack, calib, (d.dir / "frames").string()), 3, "000000.png");
  ExpectFails(d.Args(pack, calib, (d.dir / "nothing_here").string()), 3, "nothing_here");
  // One image file that is empty or damaged is named as an image, not tried as a video; a pattern
  // that matches no file is named, without the video backends' own logs before it.
  WriteFileAtomic(d.dir / "empty.png", "");
  ExpectFails(d.Args(pack, calib, (d.dir / "empty.png").string()), 3, "empty.png: cannot be read as an image");
  ExpectFails(d.Args(pack, calib, (d.dir / "frames/000000.png").string()), 3, "000000.png: cannot be read as an image");
  {
    const auto r = testing::RunCommand(d.Args(pack, calib, (d.dir / "none_%04d.png").string()));
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_NE(r.output.find("none_%04d.png: cannot be read as a video or an image sequence"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("WARN:"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("GStreamer"), std::string::npos) << r.output;
  }
  // obj_ids that do not number the pack's one model.
  ExpectFails(d.Args(pack, calib, image) + " --obj-ids 1 2", 2, "--obj-ids: 2 given for the packs' 1 model");
  ExpectFails(d.Args(pack, calib, image) + " --obj-ids 0", 2, "--obj-ids: 0 is not a positive obj_id");
  ExpectFails(d.Args(pack, calib, image) + " --obj-id -3", 2, "--obj-id: -3");
  ExpectFails(d.Args(pack, calib, image) + " --min-place-score 1.5", 2, "--min-place-score");
  ExpectFails(d.Args(pack, calib, image) + " --obj-id 2 --obj-ids 2", 2, "give one of them");
  ExpectFails(d.Args(pack, calib, image) + " --min-score 2", 2, "min-score");
  ExpectFails(d.Args(pack, calib, image) + " --score-contrast -1", 2, "--score-contrast");
  ExpectFails(d.Args(pack, calib, image) + " --frames-in-flight -1", 2, "--frames-in-flight");
  ExpectFails(d.Args(pack, calib, image) + " --region 0 0 -5 5", 2, "--region");
  ExpectFails(d.Args(pack, calib, image) + " --pose-range " + (d.dir / "no_range.yaml").string(), 3, "no_range.yaml");
  WriteFileAtomic(d.dir / "bad_range.yaml", "longitude_min_deg: -10\nlongitude_max_deg: 10\n");
  ExpectFails(d.Args(pack, calib, image) + " --pose-range " + (d.dir / "bad_range.yaml").string(), 3, "bad_range.yaml");
  ExpectFails(d.Args(pack, calib, image) + " --frames-in-flight 2 --track", 2, "--track");
  // A damaged frame among good ones, with frames matched two and three at once: the frames before
  // it are written, in order, then the run ends naming it; none after it is written.
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    fs::create_directories(d.dir / "midway");
    if (i == 2) {
      WriteFileAtomic(d.dir / "midway" / name, "not a png either");
    } else {
      fs::copy_file(d.dir / "bop/test/000001/rgb" / name, d.dir / "midway" / name, fs::copy_options::overwrite_existing);
    }
  }
  for (const char* in_flight : {"2", "3"}) {
    const auto r = testing::RunCommand(d.Args(pack, calib, (d.dir / "midway").string()) + " --threads 2 --frames-in-flight " + in_flight);
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_NE(r.output.find("000002.png"), std::string::npos) << r.output;
    const auto frames = Lines(r.output, "frame");
    ASSERT_EQ(frames.size(), 2u) << r.output;
    EXPECT_EQ(frames[0]["source"].get<std::string>().substr(frames[0]["source"].get<std::string>().size() - 10), "000000.png");
    EXPECT_EQ(frames[1]["frame"], 1);
  }
  // An overlay picture that cannot be put in place (a folder of its name is in the way): it is
  // written while the next frame is matched, and its error still ends the run, naming it.
  fs::create_directories(d.dir / "blocked/000000_overlay.png");
  ExpectFails(d.Args(pack, calib, image) + " --overlay " + (d.dir / "blocked").string(), 4, "000000_overlay.png");
}

// With an RGB-D camera's depth frames (the renderer's, 16-bit in units of 0.1 mm): the objects are
// found as without, and where the depth sees the wall behind the object instead of the object (its
// pixels set 2 m away), no pose of it there agrees: it is not reported.
TEST(MatchOnline, DepthFramesKeepWhatAgreesWithThemAndRefuteWhatTheySeeThrough) {
  Data& d = Shared();
  const std::string pack = (d.dir / "pack.h5").string(), calib = (d.dir / "bop/calibration/camera.yml").string();
  const fs::path scene = d.dir / "bop/test/000001";
  const std::string images = (scene / "rgb").string();
  const std::string depth = " --depth " + (scene / "depth").string() + " --depth-scale 0.1";
  auto r = testing::RunCommand(d.Args(pack, calib, images) + depth);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto run = Lines(r.output, "run");
  ASSERT_EQ(run.size(), 1u);
  EXPECT_EQ(run[0]["options"]["depth"], (scene / "depth").string());
  EXPECT_EQ(run[0]["options"]["depth_scale"], 0.1);
  const nlohmann::json gt = ReadJsonFile(scene / "scene_gt.json");
  // The detections within 3 cm of the pitcher's true place, per frame.
  auto at_truth = [&](const std::string& output) {
    std::set<int> frames;
    for (const auto& j : Lines(output, "detection")) {
      const auto& t = gt[std::to_string(j["im_id"].get<int>())][0]["cam_t_m2c"];
      const Eigen::Vector3d truth(t[0].get<double>() / 1000, t[1].get<double>() / 1000, t[2].get<double>() / 1000);
      const Eigen::Vector3d found(j["t_m"][0].get<double>(), j["t_m"][1].get<double>(), j["t_m"][2].get<double>());
      if ((found - truth).norm() < 0.03) frames.insert(j["im_id"].get<int>());
    }
    return frames;
  };
  EXPECT_GE(at_truth(r.output).size(), 3u) << r.output;
  for (const auto& j : Lines(r.output, "detection")) {  // the depth's view of each: the model's size, nothing seen through
    ASSERT_TRUE(j.contains("depth")) << j.dump();
    EXPECT_NEAR(j["depth"]["scale"].get<double>(), 1.0, 0.03) << j.dump();
    EXPECT_LE(j["depth"]["seen_through"].get<double>(), kSeenThroughShare) << j.dump();
  }
  const auto frames = Lines(r.output, "frame");
  ASSERT_FALSE(frames.empty());
  EXPECT_NE(frames[0]["depth_source"].get<std::string>().find("depth/000000.png"), std::string::npos) << frames[0].dump();
  // The object gone from the depth.
  fs::create_directories(d.dir / "erased");
  for (int i = 0; i < 4; ++i) {
    char name[32], mask[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    std::snprintf(mask, sizeof(mask), "%06d_000000.png", i);
    cv::Mat dm = cv::imread((scene / "depth" / name).string(), cv::IMREAD_ANYDEPTH);
    const cv::Mat m = cv::imread((scene / "mask_visib" / mask).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(dm.empty() || m.empty()) << name;
    dm.setTo(20000, m > 0);  // 2 m
    ASSERT_TRUE(cv::imwrite((d.dir / "erased" / name).string(), dm));
  }
  r = testing::RunCommand(d.Args(pack, calib, images) + " --depth " + (d.dir / "erased").string() + " --depth-scale 0.1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(at_truth(r.output).empty()) << r.output;
  // The refutations and the rivals tried after them the same on one thread as on two.
  auto detections = [&](const fs::path& depth_dir, const std::string& threads) {
    const auto out = testing::RunCommand(d.Args(pack, calib, images) + " --depth " + depth_dir.string() + " --depth-scale 0.1 " + threads);
    EXPECT_EQ(out.exit_code, 0) << out.output;
    return LinesWithoutTimes(out.output);
  };
  for (const fs::path& dir : {scene / "depth", d.dir / "erased"}) {
    const auto one = detections(dir, "--threads 1");
    EXPECT_EQ(one, detections(dir, "--threads 2 --frames-in-flight 2")) << dir;
    EXPECT_GE(one.size(), 4u) << dir;  // the frame lines, and with the depth as rendered the detections
  }
  // The pitcher 1.2 times its model: matched at the model's size (1.2 times too near), the depth
  // measures its size, and the pose in metres is the monocular one that much further: at the
  // truth, as the hypotheses' (metric) are.
  auto big = testing::RunCommand(d.pf + "render-scenes --models " + (d.dir / "manifest.json").string() + " --pose-range " + d.FarRange().string() +
                                 " --out " + (d.dir / "larger").string() + " --frames 3 --clutter 1 --scale-range 1.2 1.2 --max-offset 0.15");
  ASSERT_EQ(big.exit_code, 0) << big.output;
  big = testing::RunCommand(d.Args(pack, (d.dir / "larger/calibration/camera.yml").string(), (d.dir / "larger/test/000001/rgb").string()) + " --depth " +
                            (d.dir / "larger/test/000001/depth").string() + " --depth-scale 0.1");
  ASSERT_EQ(big.exit_code, 0) << big.output;
  const auto larger = Lines(big.output, "detection");
  EXPECT_GE(larger.size(), 2u) << big.output;
  const nlohmann::json larger_gt = ReadJsonFile(d.dir / "larger/test/000001/scene_gt.json");
  auto vec = [](const nlohmann::json& a, double unit) -> Eigen::Vector3d {
    return Eigen::Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()) * unit;
  };
  int at_truth_metric = 0;
  for (const auto& j : larger) {
    EXPECT_NEAR(j["depth"]["scale"].get<double>(), 1.2, 0.03) << j.dump();
    ASSERT_TRUE(j.contains("t_mono_m") && j.contains("scale")) << j.dump();
    EXPECT_EQ(j["scale"], j["depth"]["scale"]);
    EXPECT_LT((vec(j["t_m"], 1) - j["scale"].get<double>() * vec(j["t_mono_m"], 1)).norm(), 1e-9) << j.dump();
    const Eigen::Vector3d truth = vec(larger_gt[std::to_string(j["im_id"].get<int>())][0]["cam_t_m2c"], 0.001);
    EXPECT_GT((vec(j["t_mono_m"], 1) - truth).norm(), 0.05) << j.dump();  // the model's size: too near
    at_truth_metric += (vec(j["t_m"], 1) - truth).norm() < 0.02 * truth.norm();
  }
  EXPECT_GE(at_truth_metric, 2) << big.output;
  for (const auto& f : Lines(big.output, "frame")) {
    for (const auto& h : f["hypotheses"]) {
      for (const auto& m : h["models"]) EXPECT_TRUE(m["metric"].get<bool>()) << f.dump();
    }
  }
  // Bad depth input.
  ExpectFails(d.Args(pack, calib, images) + " --depth " + images, 3, "not a depth image");
  ExpectFails(d.Args(pack, calib, images) + " --depth " + (d.dir / "no_depth").string(), 3, "no_depth");
  ExpectFails(d.Args(pack, calib, images) + depth + " --depth-scale 0", 2, "--depth-scale");
  ExpectFails(d.Args(pack, calib, images) + depth + " --depth-noise -1", 2, "--depth-noise");
  ExpectFails(d.Args(pack, calib, images) + depth + " --no-refine", 2, "--no-refine");
  ExpectFails(d.Args(pack, calib, images) + depth + " --right " + images + " --stereo-calib " + calib, 2, "--depth");
  cv::Mat small(240, 320, CV_16U, cv::Scalar(5000));
  fs::create_directories(d.dir / "small_depth");
  ASSERT_TRUE(cv::imwrite((d.dir / "small_depth/000000.png").string(), small));
  ExpectFails(d.Args(pack, calib, images) + " --depth " + (d.dir / "small_depth").string(), 3, "320x240");
  fs::create_directories(d.dir / "short_depth");
  fs::copy_file(scene / "depth/000000.png", d.dir / "short_depth/000000.png", fs::copy_options::overwrite_existing);
  ExpectFails(d.Args(pack, calib, images) + " --depth " + (d.dir / "short_depth").string(), 3, "fewer depth frames");
}

TEST(MatchOnline, StereoPairGivesTheObjectsTrueSize) {
  Data& d = Shared();
  // The object is 20% larger than its model: the monocular match puts it 20% too near, so the
  // scenes stand farther than the pack's nearest views (Data::FarRange).
  auto r = testing::RunCommand(d.pf + "render-scenes --models " + (d.dir / "manifest.json").string() + " --pose-range " +
                               d.FarRange().string() + " --out " + (d.dir / "stereo").string() +
                               " --frames 4 --clutter 1 --scale-range 1.2 1.2 --max-offset 0.15 --stereo");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string calib = " --calib " + (d.dir / "stereo/calibration/intrinsics.yml").string() + " --stereo-calib " +
                            (d.dir / "stereo/calibration/extrinsics.yml").string();
  const std::string frames = " --input " + (d.dir / "stereo/test/000001/rgb").string() + " --right " + (d.dir / "stereo/test/000001/rgb_right").string();
  r = testing::RunCommand(d.mo + "--packs " + (d.dir / "pack.h5").string() + calib + frames);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<double> scales;
  std::istringstream in(r.output);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line);
    if (j["type"] != "detection") continue;
    if (!j["stereo"].is_object()) continue;
    scales.push_back(j["stereo"]["scale"].get<double>());
    EXPECT_GT(j["stereo"]["scale_sigma"].get<double>(), 0.0);
    // The stereo translation is the monocular one times the scale.
    EXPECT_NEAR(j["t_m"][2].get<double>(), scales.back() * j["t_mono_m"][2].get<double>(), 1e-9);
  }
  ASSERT_GE(scales.size(), 3u) << r.output;
  std::sort(scales.begin(), scales.end());
  EXPECT_NEAR(scales[scales.size() / 2], 1.2, 0.06) << "median scale of " << scales.size();
  // The same pairs side by side in one frame give the same scales.
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    cv::Mat both;
    cv::hconcat(cv::imread((d.dir / "stereo/test/000001/rgb" / name).string()), cv::imread((d.dir / "stereo/test/000001/rgb_right" / name).string()), both);
    fs::create_directories(d.dir / "sbs");
    cv::imwrite((d.dir / "sbs" / name).string(), both);
  }
  r = testing::RunCommand(d.mo + "--packs " + (d.dir / "pack.h5").string() + calib + " --side-by-side --input " + (d.dir / "sbs").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<double> sbs;
  std::istringstream in2(r.output);
  while (std::getline(in2, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line);
    if (j["type"] == "detection" && j["stereo"].is_object()) sbs.push_back(j["stereo"]["scale"].get<double>());
  }
  std::sort(sbs.begin(), sbs.end());
  EXPECT_EQ(sbs, scales);
  // Left and right swapped: every disparity is negative; no scale, a reason, and the loop goes on.
  r = testing::RunCommand(d.mo + "--packs " + (d.dir / "pack.h5").string() + calib + " --input " + (d.dir / "stereo/test/000001/rgb_right").string() +
                          " --right " + (d.dir / "stereo/test/000001/rgb").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  int swapped = 0;
  std::istringstream in3(r.output);
  while (std::getline(in3, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line);
    if (j["type"] != "detection") continue;
    EXPECT_TRUE(j["stereo"].is_null()) << line;
    EXPECT_NE(j.value("stereo_failure", "").find("swapped"), std::string::npos) << line;
    swapped++;
  }
  EXPECT_GE(swapped, 2) << r.output;
  // A baseline in the wrong unit is refused.
  r = testing::RunCommand(d.mo + "--packs " + (d.dir / "pack.h5").string() + calib + frames + " --calib-units mm");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("--calib-units"), std::string::npos) << r.output;
  r = testing::RunCommand(d.mo + "--packs " + (d.dir / "pack.h5").string() + " --calib " + (d.dir / "stereo/calibration/camera.yml").string() +
                          frames);
  EXPECT_EQ(r.exit_code, 2) << "--right without --stereo-calib: " << r.output;
}

}  // namespace
}  // namespace protofind

namespace protofind {
namespace {

TEST(MatchOnline, ModelsOfOneObjectFormAHypothesisAndAWrongModelIsUnsupported) {
  Data& d = Shared();
  // The query "pitcher" brought the pitcher, a 10% larger copy of it (as a morph would be) and a
  // frying pan (an outlier the selection kept).
  Rng rng(4);
  Mesh big = kitchen::Build("pitcher", rng, 3);
  for (auto& v : big.vertices) v *= 1.1;
  WriteMesh(d.dir / "pitcher_big.ply", big);
  Rng rng2(9);
  WriteMesh(d.dir / "bowl.ply", kitchen::Build("bowl", rng2, 3));
  const nlohmann::json manifest = {{"format", "protofind-models"}, {"format_version", 1}, {"label", "pitcher"},
                                   {"models", {{{"uid", "p"}, {"name", "pitcher"}, {"file", "pitcher.ply"}},
                                               {{"uid", "pb"}, {"name", "pitcher_big"}, {"file", "pitcher_big.ply"}},
                                               {{"uid", "bowl"}, {"name", "bowl"}, {"file", "bowl.ply"}}}}};
  WriteFileAtomic(d.dir / "three.json", manifest.dump());
  auto r = testing::RunCommand(d.pf + "build-views --models " + (d.dir / "three.json").string() + " --pose-range " + (d.dir / "range.yaml").string() +
                               " --out " + (d.dir / "three.h5").string() + " --finest-level 2 --max-views-per-level 20000");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = testing::RunCommand(d.Args((d.dir / "three.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), (d.dir / "bop/test/000001/rgb").string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto frames = Lines(r.output, "frame");
  ASSERT_EQ(frames.size(), 4u) << r.output;
  int grouped = 0;
  for (const auto& f : frames) {
    if (f["hypotheses"].empty()) continue;  // nothing found in this frame
    const auto& best = f["hypotheses"][0];
    EXPECT_TRUE(best["chosen"].get<bool>());
    std::set<std::string> members;
    for (const auto& m : best["models"]) members.insert(m["model"].get<std::string>());
    EXPECT_EQ(members.count("bowl"), 0u) << f.dump();
    ASSERT_TRUE(f["model_supports"].contains("bowl")) << f.dump();
    EXPECT_FALSE(f["model_supports"]["bowl"].get<bool>()) << f.dump();
    if (members.count("pitcher") && members.count("pitcher_big")) {
      grouped++;
      EXPECT_TRUE(f["model_supports"]["pitcher"].get<bool>());
      EXPECT_TRUE(f["model_supports"]["pitcher_big"].get<bool>());
      EXPECT_GT(best["belief"].get<double>(), 0.4);
      EXPECT_LE(best["belief"].get<double>(), 2.0 / 3.0 + 1e-9);  // two of three models, scores <= 1
    }
  }
  EXPECT_GE(grouped, 2) << r.output;
}

TEST(MatchOnline, TrackingNarrowsTheSearchAndASignalEndsTheLoopWithASummary) {
  Data& d = Shared();
  // The same frame 20 times: a camera looking at a still scene.
  for (int i = 0; i < 20; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    fs::create_directories(d.dir / "still");
    fs::copy_file(d.dir / "bop/test/000001/rgb/000001.png", d.dir / "still" / name, fs::copy_options::overwrite_existing);
  }
  const std::string args = d.Args((d.dir / "pack.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), (d.dir / "still").string());
  auto r = testing::RunCommand(args + " --track --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto dets = Lines(r.output, "detection");
  const auto frames = Lines(r.output, "frame");
  ASSERT_EQ(frames.size(), 20u);
  ASSERT_GE(dets.size(), 20u) << r.output;
  EXPECT_FALSE(dets.front()["tracked"].get<bool>());  // the first frame: the full range
  int tracked = 0;
  for (const auto& j : dets) tracked += j["tracked"].get<bool>();
  EXPECT_GE(tracked, 18) << "detections found by the narrowed search\n" << frames[1].dump() << "\n" << frames[2].dump();
  // The narrowed search finds the same pose as the full one (after refinement: the two searches
  // may place different views a few pixels apart), and is faster.
  const auto full = Lines(testing::RunCommand(args + " --threads 1").output, "detection");
  ASSERT_FALSE(full.empty());
  EXPECT_NEAR(dets.back()["t_m"][0].get<double>(), full.back()["t_m"][0].get<double>(), 0.003);
  EXPECT_NEAR(dets.back()["t_m"][1].get<double>(), full.back()["t_m"][1].get<double>(), 0.003);
  EXPECT_NEAR(dets.back()["t_m"][2].get<double>(), full.back()["t_m"][2].get<double>(), 0.02);
  const auto summary = Lines(r.output, "summary");
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0]["frames"], 20);
  EXPECT_FALSE(summary[0]["interrupted"].get<bool>());
  // SIGINT once the first frame is out: the frame in progress finishes, the summary and the BOP
  // file are written, exit code 0.
  const std::string jsonl = (d.dir / "stopped.jsonl").string();
  r = testing::RunCommand("(" + args + " --threads 1 --bop " + (d.dir / "stopped.csv").string() + " > " + jsonl +
                          " & pid=$!; for i in $(seq 600); do grep -q '\"type\":\"frame\"' " + jsonl +
                          " 2>/dev/null && break; sleep 0.05; done; kill -INT $pid; wait $pid)");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto stopped = Lines(ReadFileBytes(d.dir / "stopped.jsonl"), "summary");
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_TRUE(stopped[0]["interrupted"].get<bool>());
  EXPECT_LT(stopped[0]["frames"].get<int>(), 20);
  EXPECT_GT(stopped[0]["frames"].get<int>(), 0);
  EXPECT_TRUE(fs::exists(d.dir / "stopped.csv"));
  // The same with two frames in flight: the frames in flight are finished and written, in order.
  const std::string jsonl2 = (d.dir / "stopped2.jsonl").string();
  r = testing::RunCommand("(" + args + " --threads 2 --frames-in-flight 2 > " + jsonl2 + " & pid=$!; for i in $(seq 600); do grep -q '\"type\":\"frame\"' " +
                          jsonl2 + " 2>/dev/null && break; sleep 0.05; done; kill -INT $pid; wait $pid)");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const std::string out2 = ReadFileBytes(d.dir / "stopped2.jsonl");
  const auto stopped2 = Lines(out2, "summary");
  ASSERT_EQ(stopped2.size(), 1u);
  EXPECT_TRUE(stopped2[0]["interrupted"].get<bool>());
  const auto frames2 = Lines(out2, "frame");
  EXPECT_EQ(int(frames2.size()), stopped2[0]["frames"].get<int>());
  for (std::size_t i = 0; i < frames2.size(); ++i) EXPECT_EQ(frames2[i]["frame"].get<int>(), int(i));
}

TEST(MatchOnline, RegionAndPoseRangeNarrowTheSearch) {
  Data& d = Shared();
  const std::string image = (d.dir / "bop/test/000001/rgb/000000.png").string();
  const std::string args = d.Args((d.dir / "pack.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), image) + " --threads 2";
  auto detections = [&](const std::string& more) {
    const auto r = testing::RunCommand(args + more);
    EXPECT_EQ(r.exit_code, 0) << more << "\n" << r.output;
    return Lines(r.output, "detection");
  };
  const auto all = detections("");
  ASSERT_FALSE(all.empty());
  const double x = all[0]["x_px"].get<double>(), y = all[0]["y_px"].get<double>();
  // A region round the object finds it where the full search does; one away from it does not.
  char round[128], away[128];
  std::snprintf(round, sizeof(round), " --region %.0f %.0f 80 80", x - 40, y - 40);
  std::snprintf(away, sizeof(away), " --region %.0f %.0f 60 60", x < 320 ? 560.0 : 20.0, y < 240 ? 400.0 : 20.0);
  const auto there = detections(round);
  ASSERT_FALSE(there.empty());
  EXPECT_NEAR(there[0]["t_m"][0].get<double>(), all[0]["t_m"][0].get<double>(), 0.002);
  EXPECT_NEAR(there[0]["t_m"][2].get<double>(), all[0]["t_m"][2].get<double>(), 0.01);
  for (const auto& j : detections(away)) EXPECT_GT(std::hypot(j["x_px"].get<double>() - x, j["y_px"].get<double>() - y), 40) << j.dump();
  // The pack's own pose range changes nothing; one of distances the pack does not have finds
  // nothing; the run line names the range file with its hash.
  auto range = [&](const std::string& name, double d_lo, double d_hi) {
    std::string text = kRange;
    const auto at = text.find("distance_min_m");
    text = text.substr(0, at) + "distance_min_m: " + std::to_string(d_lo) + "\ndistance_max_m: " + std::to_string(d_hi) + "\n" +
           text.substr(text.find("camera:"));
    WriteFileAtomic(d.dir / name, text);
    return " --pose-range " + (d.dir / name).string();
  };
  auto strip = [](std::vector<nlohmann::json> lines) {
    for (auto& j : lines) j.erase("time_s");
    return lines;
  };
  EXPECT_EQ(strip(detections(range("same_range.yaml", 0.45, 0.6))), strip(all));
  EXPECT_TRUE(detections(range("far_range.yaml", 0.8, 0.9)).empty());
  const auto far = testing::RunCommand(d.mo.substr(0, d.mo.find(" --log-level")) + " --packs " + (d.dir / "pack.h5").string() + " --calib " +
                                       (d.dir / "bop/calibration/camera.yml").string() + " --input " + image + range("far_range.yaml", 0.8, 0.9));
  EXPECT_NE(far.output.find("none of its views lies inside --pose-range"), std::string::npos) << far.output;
  const auto r = testing::RunCommand(args + range("same_range.yaml", 0.45, 0.6));
  const auto run = Lines(r.output, "run");
  ASSERT_EQ(run.size(), 1u);
  bool named = false;
  for (const auto& in : run[0]["inputs"]) named = named || (in["role"] == "pose_range" && in["sha256"].get<std::string>().size() == 64);
  EXPECT_TRUE(named) << run[0].dump();
}

TEST(MatchOnline, LensDistortionIsTakenOutOfTheFramesBeforeMatching) {
  Data& d = Shared();
  const std::string pack = (d.dir / "pack.h5").string();
  const std::string image = (d.dir / "bop/test/000001/rgb/000001.png").string();
  auto first = [&](const std::string& calib, const std::string& input, const std::string& more) {
    const auto r = testing::RunCommand(d.Args(pack, calib, input) + " --threads 2" + more);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const auto dets = Lines(r.output, "detection");
    return dets.empty() ? nlohmann::json() : dets[0];
  };
  const nlohmann::json pinhole = first((d.dir / "bop/calibration/camera.yml").string(), image, "");
  ASSERT_FALSE(pinhole.is_null());
  // The same frame through a lens with barrel distortion, and its calibration saying so.
  CameraCalibration lens;
  lens.camera = {525, 525, 319.5, 239.5, 640, 480};
  lens.distortion = {-0.3, 0.1, 0.0, 0.0, 0.0};
  fs::create_directories(d.dir / "lens");
  cv::imwrite((d.dir / "lens/000001.png").string(), testing::Distorted(cv::imread(image, cv::IMREAD_COLOR), lens));
  {
    cv::FileStorage out((d.dir / "lens/camera.yml").string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << (cv::Mat_<double>(3, 3) << 525, 0, 319.5, 0, 525, 239.5, 0, 0, 1)
        << "distortion_coefficients" << cv::Mat(lens.distortion, true).reshape(1, 1);
  }
  const std::string calib = (d.dir / "lens/camera.yml").string(), frame = (d.dir / "lens/000001.png").string();
  const nlohmann::json undone = first(calib, frame, "");
  ASSERT_FALSE(undone.is_null());
  auto off_mm = [&](const nlohmann::json& j) {
    double s = 0;
    for (int i = 0; i < 3; ++i) s += std::pow(j["t_m"][i].get<double>() - pinhole["t_m"][i].get<double>(), 2);
    return 1000 * std::sqrt(s);
  };
  EXPECT_LT(off_mm(undone), 1.0) << undone.dump();
  // Taken as it is (--no-undistort, as for frames already undistorted), the object is placed
  // where the distortion moved it.
  const nlohmann::json kept = first(calib, frame, " --no-undistort");
  std::printf("undistorted: %.2f mm off the pinhole frame's pose; as it is: %.2f mm\n", off_mm(undone), kept.is_null() ? -1.0 : off_mm(kept));
  ASSERT_FALSE(kept.is_null());
  EXPECT_GT(off_mm(kept), 2 * off_mm(undone)) << kept.dump();
}

TEST(MatchOnline, SameDetectionsOnOneAndTwoThreadsAndWithFramesInFlight) {
  Data& d = Shared();
  const std::string args =
      d.Args((d.dir / "pack.h5").string(), (d.dir / "bop/calibration/camera.yml").string(), (d.dir / "bop/test/000001/rgb").string());
  // The detections and frame lines, without their times, and the summary's frames in flight.
  auto run = [&](int threads, int in_flight, int* in_flight_used) {
    const auto r = testing::RunCommand(args + " --threads " + std::to_string(threads) + " --frames-in-flight " + std::to_string(in_flight));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const auto summary = Lines(r.output, "summary");
    *in_flight_used = summary.size() == 1 ? summary[0]["frames_in_flight"].get<int>() : -1;
    return LinesWithoutTimes(r.output);
  };
  int used = 0;
  const auto one = run(1, 0, &used);
  EXPECT_EQ(used, 1);  // one thread: one frame at a time
  ASSERT_FALSE(one.empty());
  for (const auto& [threads, in_flight] : {std::pair{2, 0}, std::pair{2, 1}, std::pair{2, 3}, std::pair{1, 2}}) {
    const auto other = run(threads, in_flight, &used);
    EXPECT_EQ(used, in_flight > 0 ? in_flight : 2) << threads << " threads";
    ASSERT_EQ(one.size(), other.size()) << threads << " threads, " << in_flight << " in flight";
    for (std::size_t i = 0; i < one.size(); ++i) EXPECT_EQ(one[i], other[i]) << "line " << i << ", " << threads << " threads, " << in_flight << " in flight";
  }
}

}  // namespace
}  // namespace protofind
