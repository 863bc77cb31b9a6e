// match-online: the robot-side matcher. Loads view packs and a camera calibration, reads frames,
// and writes one JSON line per detection (and a BOP CSV and overlay pictures on request).
// Links the common and formats layers, OpenCV and TBB; never assimp or Embree.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "common/cli.h"
#include "common/error.h"
#include "common/files.h"
#include "common/log.h"
#include "common/threading.h"
#include "common/version.h"
#include "formats/calibration.h"
#include "formats/detections.h"
#include "formats/view_pack.h"
#include "online/search/gradient_pyramid.h"
#include "online/refine/pose_refinement.h"
#include "online/search/shape_search.h"
#include "online/stereo/stereo_scale.h"
#include <opencv2/calib3d.hpp>

namespace fs = std::filesystem;
using namespace protofind;

namespace {

struct Options {
  std::vector<fs::path> packs;
  fs::path calib, bop, overlay;
  fs::path stereo_calib;  // extrinsics.yml of stereo_calib; --calib is then its intrinsics.yml
  std::string input, right;
  std::string calib_units = "m";
  SearchOptions search;
  double roll_min_deg = 0, roll_max_deg = 0;
  int threads = 0;
  int scene_id = 1;
  std::vector<int> obj_ids;
  int obj_id = 0;  // > 0: every model is this object
  bool refine = true;
};

// Frames from an image, a folder of images, an image-sequence pattern, a video or a device.
class FrameSource {
 public:
  explicit FrameSource(const std::string& input) : input_(input) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      for (const auto& e : fs::directory_iterator(input)) {
        const std::string ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff" || ext == ".pgm" || ext == ".ppm")) {
          files_.push_back(e.path());
        }
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) throw InputError(input + ": the folder holds no images");
    } else if (fs::is_regular_file(input, ec) && !cv::imread(input, cv::IMREAD_UNCHANGED).empty()) {
      files_.push_back(input);
    } else if (!input.empty() && std::all_of(input.begin(), input.end(), ::isdigit)) {
      if (!capture_.open(std::stoi(input))) throw InputError("camera device " + input + " cannot be opened");
    } else if (input.find('%') != std::string::npos || fs::is_regular_file(input, ec)) {
      if (!capture_.open(input)) throw InputError(input + ": cannot be read as a video or an image sequence");
    } else {
      throw InputError(input + ": no such image, folder, video or sequence");
    }
  }
  // False at the end. InputError for an unreadable file.
  bool Next(cv::Mat* frame, std::string* name, int* im_id) {
    if (!files_.empty()) {
      if (next_ >= files_.size()) return false;
      const fs::path& p = files_[next_];
      *frame = cv::imread(p.string(), cv::IMREAD_COLOR);
      if (frame->empty()) throw InputError(p.string() + ": cannot be read as an image");
      *name = p.string();
      const std::string stem = p.stem().string();
      *im_id = !stem.empty() && std::all_of(stem.begin(), stem.end(), ::isdigit) ? std::stoi(stem) : int(next_);
      next_++;
      return true;
    }
    if (!capture_.read(*frame) || frame->empty()) return false;
    *name = input_ + "#" + std::to_string(next_);
    *im_id = int(next_++);
    return true;
  }

 private:
  std::string input_;
  std::vector<fs::path> files_;
  cv::VideoCapture capture_;
  std::size_t next_ = 0;
};

void CheckCamera(const CameraIntrinsics& pack, const CameraIntrinsics& calib, const std::string& pack_name, const std::string& calib_name) {
  const bool same = pack.width == calib.width && pack.height == calib.height && std::abs(pack.fx / calib.fx - 1) < 0.01 &&
                    std::abs(pack.fy / calib.fy - 1) < 0.01 && std::abs(pack.cx - calib.cx) < 2 && std::abs(pack.cy - calib.cy) < 2;
  if (!same) {
    char buf[400];
    std::snprintf(buf, sizeof(buf), "%s: built for a %dx%d camera with f %.1f/%.1f, c %.1f/%.1f, but %s says %dx%d, f %.1f/%.1f, c %.1f/%.1f; "
                  "rebuild the pack for this camera",
                  pack_name.c_str(), pack.width, pack.height, pack.fx, pack.fy, pack.cx, pack.cy, calib_name.c_str(), calib.width, calib.height,
                  calib.fx, calib.fy, calib.cx, calib.cy);
    throw InputError(buf);
  }
}

void DrawOverlay(cv::Mat* image, const SearchModels& models, const Match& m) {
  const auto& model = models.models[std::size_t(m.model)];
  const auto& view = model.levels.front().views[std::size_t(m.view)];
  const double scale = std::pow(2.0, model.levels.front().level);
  const CameraIntrinsics& k = models.camera;
  const Eigen::Matrix3d r = PlacementRotation(k, m.x, m.y, m.rotation_rad);
  for (const auto& f : view.features) {
    const Eigen::Vector2d u = PlaceFeature(k, r, f, scale);
    const cv::Point2d p(u.x(), u.y());
    cv::circle(*image, p, std::max(1, int(scale / 2)), {40, 230, 40}, cv::FILLED, cv::LINE_AA);
  }
  cv::rectangle(*image, m.box, {0, 200, 255}, 1);
  char text[160];
  std::snprintf(text, sizeof(text), "%s %.2f", model.name.c_str(), m.score);
  cv::putText(*image, text, {int(m.box.x), std::max(12, int(m.box.y) - 4)}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 200, 255}, 1, cv::LINE_AA);
}

int Run(const Options& o) {
  o.search.Check();
  const auto limit = LimitThreads(o.threads);
  // Packs: each becomes its own set of models; all must be for the calibration's camera.
  std::vector<std::unique_ptr<SearchModels>> packs;
  std::vector<std::string> pack_names;
  for (const auto& p : o.packs) {
    packs.push_back(std::make_unique<SearchModels>(ReadViewPack(p), p.string()));
    pack_names.push_back(p.string());
  }
  // The pyramid every frame needs: down to the coarsest level any pack stores. And each pack's
  // first model in the numbering of obj_ids.
  GradientPyramidOptions gp;
  gp.levels = 1;
  gp.min_contrast = o.search.min_contrast;
  std::vector<int> first_model;
  int models_so_far = 0;
  for (const auto& p : packs) {
    first_model.push_back(models_so_far);
    models_so_far += int(p->models.size());
    for (const auto& m : p->models) gp.levels = std::max(gp.levels, m.levels.back().level + 1);
  }
  if (o.search.levels > 0) gp.levels = o.search.levels;
  FrameSource frames(o.input);
  std::unique_ptr<FrameSource> right_frames;
  if (!o.right.empty()) {
    if (o.stereo_calib.empty()) throw UsageError("--right needs --stereo-calib (the pair's extrinsics.yml)");
    right_frames = std::make_unique<FrameSource>(o.right);
  }
  const double units_per_metre = o.calib_units == "m" ? 1.0 : o.calib_units == "cm" ? 100.0 : o.calib_units == "mm" ? 1000.0 : 0.0;
  if (units_per_metre == 0) throw UsageError("--calib-units: '" + o.calib_units + "' is not m, cm or mm");
  std::optional<StereoCalibration> stereo;
  cv::Mat map_lx, map_ly, map_rx, map_ry;
  cv::Mat right_frame;
  cv::Mat frame;
  std::string name;
  int im_id = 0;
  std::optional<CameraCalibration> calib;
  std::vector<Detection> bop;
  if (!o.overlay.empty()) EnsureDirectory(o.overlay);
  int frame_index = 0;
  SearchOptions search = o.search;
  search.roll_min_rad = o.roll_min_deg * M_PI / 180;
  search.roll_max_rad = o.roll_max_deg * M_PI / 180;
  std::size_t total = 0;
  double total_time = 0;
  while (frames.Next(&frame, &name, &im_id)) {
    if (right_frames) {
      std::string right_name;
      int right_id = 0;
      if (!right_frames->Next(&right_frame, &right_name, &right_id)) throw InputError(o.right + ": fewer right frames than left ones");
      if (right_frame.size() != frame.size()) throw InputError(right_name + ": the right frame's size differs from the left's");
      if (!stereo) {
        stereo = ReadStereoCalibration(o.calib, o.stereo_calib, units_per_metre, {frame.cols, frame.rows});
        if (!stereo->rectified) {
          // An unrectified pair: the rectification maps, once.
          auto to_cv = [](const Eigen::MatrixXd& m) {
            cv::Mat c(int(m.rows()), int(m.cols()), CV_64F);
            for (int i = 0; i < c.rows; ++i)
              for (int j = 0; j < c.cols; ++j) c.at<double>(i, j) = m(i, j);
            return c;
          };
          auto k = [](const CameraIntrinsics& c) { cv::Mat m = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1); return m; };
          cv::initUndistortRectifyMap(k(stereo->left.camera), cv::Mat(stereo->left.distortion), to_cv(stereo->R1), to_cv(stereo->P1), frame.size(),
                                      CV_32FC1, map_lx, map_ly);
          cv::initUndistortRectifyMap(k(stereo->right.camera), cv::Mat(stereo->right.distortion), to_cv(stereo->R2), to_cv(stereo->P2),
                                      frame.size(), CV_32FC1, map_rx, map_ry);
          PF_LOG_INFO("{}: an unrectified pair; rectifying every frame", o.stereo_calib.string());
        }
        calib = CameraCalibration{stereo->rectified_camera(), {}};
        for (std::size_t i = 0; i < packs.size(); ++i) CheckCamera(packs[i]->camera, calib->camera, pack_names[i], o.calib.string() + " (rectified)");
      }
      if (!map_lx.empty()) {
        cv::Mat a, b;
        cv::remap(frame, a, map_lx, map_ly, cv::INTER_LINEAR);
        cv::remap(right_frame, b, map_rx, map_ry, cv::INTER_LINEAR);
        frame = a;
        right_frame = b;
      }
    }
    if (!calib) {
      calib = ReadCameraCalibration(o.calib, std::make_pair(frame.cols, frame.rows));
      if (calib->has_distortion()) PF_LOG_WARN("{}: distortion is not removed yet; frames are used as they are", o.calib.string());
      for (std::size_t i = 0; i < packs.size(); ++i) CheckCamera(packs[i]->camera, calib->camera, pack_names[i], o.calib.string());
    }
    if (frame.cols != calib->camera.width || frame.rows != calib->camera.height) {
      throw InputError(name + ": the frame is " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) + ", the calibration " +
                       std::to_string(calib->camera.width) + "x" + std::to_string(calib->camera.height));
    }
    const auto start = std::chrono::steady_clock::now();
    const auto pyramid = BuildGradientPyramid(frame, gp);
    std::vector<std::pair<std::size_t, Match>> found;
    std::vector<GradientLevel> right_pyramid;
    if (stereo) right_pyramid = BuildGradientPyramid(right_frame, GradientPyramidOptions{1, o.search.min_contrast});
    std::vector<StereoScale> scales;
    std::vector<RefinedPose> refined;
    for (std::size_t pi = 0; pi < packs.size(); ++pi) {
      for (const auto& m : Search(*packs[pi], pyramid, search)) {
        RefinedPose r;
        r.camera_from_object = m.camera_from_object;
        r.score = m.score;
        const auto& view = packs[pi]->models[std::size_t(m.model)].levels.front().views[std::size_t(m.view)];
        if (o.refine) {
          // The matched view's edge points, pulled onto the full-resolution image edges.
          std::vector<EdgePoint> points;
          for (const auto& f : view.features) points.push_back({f.point_m.cast<double>(), double(f.angle) + m.rotation_rad});
          r = RefinePose(points, pyramid[0], packs[pi]->camera, m.camera_from_object);
          // The score is recomputed at the refined pose, on the full image; a match whose edges
          // do not hold up there is dropped.
          if (r.score < o.search.min_score) continue;
        }
        found.emplace_back(pi, m);
        StereoScale sc;
        if (stereo) {
          std::vector<Eigen::Vector3d> pts;
          std::vector<double> angles;
          for (const auto& f : view.features) {
            pts.push_back(f.point_m.cast<double>());
            angles.push_back(double(f.angle) + m.rotation_rad);
          }
          sc = MeasureStereoScale(pts, angles, r.camera_from_object, right_pyramid[0], calib->camera, stereo->baseline_m);
        }
        scales.push_back(sc);
        refined.push_back(r);
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    total_time += seconds;
    cv::Mat overlay = o.overlay.empty() ? cv::Mat() : frame.clone();
    for (std::size_t fi = 0; fi < found.size(); ++fi) {
      const auto& [pi, m] = found[fi];
      const RefinedPose& rp = refined[fi];
      const StereoScale& sc = scales[fi];
      const auto& model = packs[pi]->models[std::size_t(m.model)];
      const int global = first_model[pi] + m.model;
      const int obj_id = o.obj_id > 0 ? o.obj_id : global < int(o.obj_ids.size()) ? o.obj_ids[std::size_t(global)] : global + 1;
      const Eigen::Matrix3d r = rp.camera_from_object.linear();
      const Eigen::Vector3d t = rp.camera_from_object.translation();
      std::vector<double> covariance(rp.covariance.data(), rp.covariance.data() + 36);
      nlohmann::json line = {{"frame", frame_index},
                             {"source", name},
                             {"scene_id", o.scene_id},
                             {"im_id", im_id},
                             {"obj_id", obj_id},
                             {"pack", pack_names[pi]},
                             {"model", model.name},
                             {"label", model.label},
                             {"score", rp.score},
                             {"search_score", m.score},
                             {"R", {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)}},
                             {"t_m", {t.x(), t.y(), t.z()}},
                             {"x_px", m.x},
                             {"y_px", m.y},
                             {"rotation_deg", m.rotation_rad * 180 / M_PI},
                             {"view", m.view},
                             {"refined", o.refine},
                             {"refine_rms_px", rp.rms_px},
                             {"covariance", covariance},
                             {"time_s", seconds}};
      if (sc.ok) {
        const Eigen::Vector3d ts = sc.camera_from_object.translation();
        line["stereo"] = {{"disparity_px", sc.disparity_px}, {"scale", sc.scale}, {"scale_sigma", sc.scale_sigma}, {"score", sc.score}};
        // The pose in metres is the stereo one; the monocular one stays beside it.
        line["t_mono_m"] = line["t_m"];
        line["t_m"] = {ts.x(), ts.y(), ts.z()};
        line["scale"] = sc.scale;
      } else if (stereo) {
        line["stereo"] = nullptr;  // the edges were not found again in the right image
      }
      std::cout << line.dump() << "\n";
      Detection d;
      d.scene_id = o.scene_id;
      d.im_id = im_id;
      d.obj_id = obj_id;
      d.score = rp.score;
      d.R = r;
      d.t_mm = 1000 * (sc.ok ? Eigen::Vector3d(sc.camera_from_object.translation()) : t);
      if (sc.ok) d.scale = sc.scale;
      d.time_s = seconds;
      bop.push_back(d);
      if (!overlay.empty()) DrawOverlay(&overlay, *packs[pi], m);
      total++;
    }
    std::cout.flush();
    if (!overlay.empty()) {
      std::vector<uchar> png;
      cv::imencode(".png", overlay, png);
      const fs::path out = o.overlay / (fs::path(name).stem().string() + "_overlay.png");
      WriteFileAtomic(out, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    }
    PF_LOG_INFO("{}: {} detections in {:.3f} s", name, found.size(), seconds);
    frame_index++;
  }
  if (frame_index == 0) throw InputError(o.input + ": no frame could be read");
  if (!o.bop.empty()) WriteBopCsv(o.bop, bop);
  PF_LOG_INFO("match-online: {} frames, {} detections, {:.3f} s per frame", frame_index, total, total_time / frame_index);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Command c{"match-online", "find the objects of view packs in camera frames", [](CLI::App& app) {
              auto o = std::make_shared<Options>();
              app.add_option("--packs", o->packs, "view packs (.h5) of build-views")->required();
              app.add_option("--calib", o->calib, "camera calibration: OpenCV FileStorage (YAML/XML) or ROS camera_info YAML")->required();
              app.add_option("--input", o->input, "an image, a folder of images, a pattern (img_%04d.png), a video or a camera number")->required();
              app.add_option("--right", o->right, "right frames of a stereo pair (same kinds as --input)");
              app.add_option("--stereo-calib", o->stereo_calib, "the pair's extrinsics.yml (R T R1 R2 P1 P2 Q); --calib is then intrinsics.yml (M1 D1 M2 D2)");
              app.add_option("--calib-units", o->calib_units, "unit of T in --stereo-calib: m, cm or mm")->capture_default_str();
              app.add_option("--bop", o->bop, "also write the detections as BOP CSV (stereo poses when there are)");
              app.add_option("--overlay", o->overlay, "write each frame with the matched edges drawn over it here");
              app.add_option("--min-score", o->search.min_score, "lowest score of a match")->capture_default_str()->check(CLI::Range(0.0, 1.0));
              app.add_option("--greediness", o->search.greediness, "0: thorough, 1: fast")->capture_default_str()->check(CLI::Range(0.0, 1.0));
              app.add_option("--num-matches", o->search.num_matches, "matches per model (0: all)")->capture_default_str();
              app.add_option("--max-overlap", o->search.max_overlap, "largest overlap of two matches")->capture_default_str()->check(CLI::Range(0.0, 1.0));
              app.add_option("--min-contrast", o->search.min_contrast, "smallest image gradient that counts")->capture_default_str();
              app.add_option("--levels", o->search.levels, "pyramid levels (0: the pack's)")->capture_default_str();
              app.add_option("--roll-min-deg", o->roll_min_deg, "narrow the in-plane rotation range (with --roll-max-deg)");
              app.add_option("--roll-max-deg", o->roll_max_deg, "narrow the in-plane rotation range");
              app.add_option("--candidates", o->search.candidates, "top-level candidates tracked down per model")->capture_default_str();
              app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
              app.add_flag("!--no-refine", o->refine, "skip the least-squares pose refinement");
              app.add_option("--scene-id", o->scene_id, "scene_id written with the detections")->capture_default_str();
              app.add_option("--obj-ids", o->obj_ids, "obj_id per model, in pack order (default: 1, 2, ...)");
              app.add_option("--obj-id", o->obj_id, "one obj_id for every model (all models are one object, as a query's inliers and morphs are)");
              return [o] { return Run(*o); };
            }};
  return RunCommandLine("match-online", "match-online: find modelled objects in camera frames", {c}, argc, argv, true);
}
