#include "offline/eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/version.h"
#include "formats/detections.h"
#include "formats/mesh_io.h"
#include "offline/eval/pose_metrics.h"
#include "offline/eval/vsd.h"

#include <opencv2/imgcodecs.hpp>

namespace fs = std::filesystem;

namespace protofind {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct GtInstance {
  int obj_id = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // camera from model, mm
  double visible = 1;
};

struct Image {
  CameraIntrinsics camera;
  std::vector<GtInstance> gt;
  fs::path depth;          // the test depth image, empty when the dataset has none
  double depth_scale = 1;  // millimetres per depth unit
};

// VSD as BOP 2019 takes it: delta 15 mm, tau 0.05 to 0.5 of the diameter (and 20 mm, the SIXD
// challenge's single tau, for the recall at VSD < 0.3).
constexpr double kVsdDeltaMm = 15, kVsdTauMm = 20, kVsdTheta = 0.3;
constexpr std::size_t kVsdTaus = 11;  // the ten of AR_VSD, then kVsdTauMm

struct ObjectInfo {
  std::unique_ptr<PoseMetrics> metrics;
  std::unique_ptr<VsdMetric> vsd;
  bool symmetric = false;
  double model_scale = 0;  // 0: unknown
};

Eigen::Isometry3d Pose(const nlohmann::json& r, const nlohmann::json& t, const std::string& where) {
  if (!r.is_array() || r.size() != 9 || !t.is_array() || t.size() != 3) throw InputError(where + ": cam_R_m2c / cam_t_m2c malformed");
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 9; ++i) p.linear()(i / 3, i % 3) = r.at(std::size_t(i)).get<double>();
  p.translation() = Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>());
  return p;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5))];
}

struct Tally {
  std::vector<double> target_mssd, target_mspd, target_addx;  // per target: matched error or inf, in units of the thresholds below
  std::vector<double> target_visible;                          // per target: visib_fract
  // Per tau (0.05 .. 0.5 of the diameter, then kVsdTauMm), per target of an image with depth: its
  // VSD (1 where unmatched); and the target's visib_fract.
  std::vector<std::vector<double>> target_vsd = std::vector<std::vector<double>>(kVsdTaus);
  std::vector<double> target_vsd_visible;
  std::vector<double> det_vsd;  // per counted detection of an image with depth: VSD at kVsdTauMm (1 where unmatched)
  std::vector<double> det_addx, det_mspd;                      // per counted detection
  std::vector<double> add, adds, rot, trans, scale;            // matched targets
  std::vector<double> distance;                                // matched targets: |distance / true distance - 1|
  std::vector<double> trans_rel;                               // matched targets: translation error / true distance
  double fp = 0;
};

nlohmann::json Summarise(const Tally& t, std::size_t images) {
  auto share = [](const std::vector<double>& v, double limit) {
    if (v.empty()) return 0.0;
    double n = 0;
    for (double x : v) n += x < limit;
    return n / double(v.size());
  };
  double ar_mssd = 0, ar_mspd = 0;
  for (int k = 1; k <= 10; ++k) {
    ar_mssd += share(t.target_mssd, 0.05 * k) / 10;  // in units of the diameter
    ar_mspd += share(t.target_mspd, 5.0 * k) / 10;   // in pixels at 640 px width
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? std::nan("") : s / double(v.size());
  };
  // Over the targets seen at least `lo` and less than `hi`, the share whose error is `within`;
  // and the counted detections that are not.
  auto recall = [](const std::vector<double>& errors, const std::vector<double>& visible, auto within, double lo, double hi) -> nlohmann::json {
    double n = 0, found = 0;
    for (std::size_t i = 0; i < errors.size(); ++i) {
      if (visible[i] < lo || visible[i] >= hi) continue;
      n++;
      found += within(errors[i]);
    }
    return n > 0 ? nlohmann::json(found / n) : nlohmann::json(nullptr);
  };
  auto off = [](const std::vector<double>& errors, auto within) {
    double n = 0;
    for (double e : errors) n += !within(e);
    return n;
  };
  const auto mspd_ok = [](double e) { return e <= 10.0; };  // px at 640 px width
  const auto vsd_ok = [](double e) { return e < kVsdTheta; };
  auto recall_mspd = [&](double lo, double hi) { return recall(t.target_mspd, t.target_visible, mspd_ok, lo, hi); };
  auto recall_vsd = [&](double lo, double hi) { return recall(t.target_vsd.back(), t.target_vsd_visible, vsd_ok, lo, hi); };
  const double fp_mspd = off(t.det_mspd, mspd_ok);
  // AR_VSD over the ten taus and thresholds 0.05 .. 0.5.
  double ar_vsd = 0;
  for (std::size_t k = 0; k + 1 < kVsdTaus; ++k)
    for (int th = 1; th <= 10; ++th) ar_vsd += share(t.target_vsd[k], 0.05 * th) / 100;
  nlohmann::json j = {{"targets", t.target_mssd.size()},
                      {"detections", t.det_addx.size()},
                      {"ar_mssd", ar_mssd},
                      {"ar_mspd", ar_mspd},
                      {"ar", 0.5 * (ar_mssd + ar_mspd)},
                      {"recall_addx_10", share(t.target_addx, 0.1)},
                      {"precision_addx_10", share(t.det_addx, 0.1)},
                      {"add_mean_mm", mean(t.add)},
                      {"adds_mean_mm", mean(t.adds)},
                      {"rotation_deg_median", Quantile(t.rot, 0.5)},
                      {"rotation_deg_p90", Quantile(t.rot, 0.9)},
                      {"translation_mm_median", Quantile(t.trans, 0.5)},
                      {"translation_mm_p90", Quantile(t.trans, 0.9)},
                      {"false_positives_per_frame", images ? t.fp / double(images) : 0.0},
                      {"recall_mspd_10", recall_mspd(0.0, 2.0)},
                      {"recall_mspd_10_unoccluded", recall_mspd(0.95, 2.0)},
                      {"recall_mspd_10_occluded_5_25", recall_mspd(0.75, 0.95)},
                      {"recall_mspd_10_occluded_over_25", recall_mspd(0.0, 0.75)},
                      {"false_positives_mspd_10_per_100_frames", images ? 100.0 * fp_mspd / double(images) : 0.0}};
  if (!t.target_vsd_visible.empty()) {
    j["ar_vsd"] = ar_vsd;
    j["vsd_targets"] = t.target_vsd_visible.size();
    j["recall_vsd_03"] = recall_vsd(0.0, 2.0);
    j["recall_vsd_03_unoccluded"] = recall_vsd(0.95, 2.0);
    j["recall_vsd_03_occluded_5_25"] = recall_vsd(0.75, 0.95);
    j["recall_vsd_03_occluded_over_25"] = recall_vsd(0.0, 0.75);
    j["false_positives_vsd_03_per_100_frames"] = images ? 100.0 * off(t.det_vsd, vsd_ok) / double(images) : 0.0;
  }
  if (!t.scale.empty()) {
    j["scale_error_median"] = Quantile(t.scale, 0.5);
    j["scale_error_p90"] = Quantile(t.scale, 0.9);
  }
  if (!t.trans_rel.empty()) {
    j["translation_rel_median"] = Quantile(t.trans_rel, 0.5);
    j["translation_rel_p90"] = Quantile(t.trans_rel, 0.9);
  }
  if (!t.distance.empty()) {
    j["distance_error_median"] = Quantile(t.distance, 0.5);
    j["distance_error_p90"] = Quantile(t.distance, 0.9);
  }
  for (auto& [k, v] : j.items()) {
    if (v.is_number_float() && !std::isfinite(v.get<double>())) v = nullptr;
  }
  return j;
}

void Append(Tally* into, const Tally& t) {
  auto cat = [](std::vector<double>& a, const std::vector<double>& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(into->target_mssd, t.target_mssd);
  cat(into->target_mspd, t.target_mspd);
  cat(into->target_addx, t.target_addx);
  cat(into->target_visible, t.target_visible);
  for (std::size_t k = 0; k < kVsdTaus; ++k) cat(into->target_vsd[k], t.target_vsd[k]);
  cat(into->det_vsd, t.det_vsd);
  cat(into->target_vsd_visible, t.target_vsd_visible);
  cat(into->det_addx, t.det_addx);
  cat(into->det_mspd, t.det_mspd);
  cat(into->add, t.add);
  cat(into->adds, t.adds);
  cat(into->rot, t.rot);
  cat(into->trans, t.trans);
  cat(into->scale, t.scale);
  cat(into->distance, t.distance);
  cat(into->trans_rel, t.trans_rel);
  into->fp += t.fp;
}

}  // namespace

nlohmann::json Evaluate(const EvalOptions& o) {
  if (o.gt.empty()) throw UsageError("--gt: the dataset folder is required");
  if (o.detections.empty()) throw UsageError("--detections: the detection file is required");
  fs::path split = o.gt / o.split;
  if (o.split.empty()) {
    for (const char* s : {"test", "val", "train"}) {
      if (fs::is_directory(o.gt / s)) {
        split = o.gt / s;
        break;
      }
    }
  }
  if (!fs::is_directory(split) || split == o.gt) throw InputError(o.gt.string() + ": no split folder (test, val or train; or give --split)");

  // Objects: models_info.json and the models (BOP: millimetres).
  const auto models_info = ReadJsonFile(o.gt / "models" / "models_info.json");
  std::map<int, ObjectInfo> objects;
  for (const auto& [key, info] : models_info.items()) {
    const std::string where = (o.gt / "models" / "models_info.json").string() + ": object " + key;
    const int id = std::stoi(key);
    char name[32];
    std::snprintf(name, sizeof(name), "obj_%06d.ply", id);
    MeshLoadOptions mm;
    mm.units = "mm";
    mm.rest_on_plane = false;
    const Mesh mesh = LoadMesh(o.gt / "models" / name, mm).mesh;
    ModelForMetrics m;
    const std::size_t stride = std::max<std::size_t>(1, mesh.vertices.size() / 1500);
    for (std::size_t i = 0; i < mesh.vertices.size(); i += stride) m.points_mm.push_back(1000.0 * mesh.vertices[i]);
    if (!info.contains("diameter") || !info["diameter"].is_number() || !(info["diameter"].get<double>() > 0)) {
      throw InputError(where + ": diameter is missing or not positive");
    }
    m.diameter_mm = info["diameter"].get<double>();
    ObjectInfo oi;
    if (info.contains("symmetries_continuous")) {
      for (const auto& s : info["symmetries_continuous"]) {
        const auto& a = s.at("axis");
        const auto& off = s.at("offset");
        const auto sym = DiscretiseContinuousSymmetry(Eigen::Vector3d(a.at(0), a.at(1), a.at(2)), Eigen::Vector3d(off.at(0), off.at(1), off.at(2)),
                                                      m.points_mm, m.diameter_mm);
        m.symmetries.insert(m.symmetries.end(), sym.begin(), sym.end());
      }
    }
    if (info.contains("symmetries_discrete")) {
      for (const auto& s : info["symmetries_discrete"]) {
        if (!s.is_array() || s.size() != 16) throw InputError(where + ": symmetries_discrete entries must be 16 numbers");
        Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
        for (int i = 0; i < 12; ++i) t.matrix()(i / 4, i % 4) = s.at(std::size_t(i)).get<double>();
        m.symmetries.push_back(t);
      }
    }
    oi.symmetric = !m.symmetries.empty();
    oi.model_scale = info.value("model_scale", 0.0);
    oi.metrics = std::make_unique<PoseMetrics>(std::move(m));
    oi.vsd = std::make_unique<VsdMetric>(mesh);
    objects[id] = std::move(oi);
  }

  // Ground truth per image.
  std::map<std::pair<int, int>, Image> images;
  std::vector<fs::path> scenes;
  for (const auto& e : fs::directory_iterator(split)) {
    if (e.is_directory() && fs::exists(e.path() / "scene_gt.json")) scenes.push_back(e.path());
  }
  std::sort(scenes.begin(), scenes.end());
  if (scenes.empty()) throw InputError(split.string() + ": holds no scene folder with a scene_gt.json");
  for (const auto& scene : scenes) {
    const int scene_id = std::stoi(scene.filename().string());
    const auto gt = ReadJsonFile(scene / "scene_gt.json");
    const auto cams = ReadJsonFile(scene / "scene_camera.json");
    nlohmann::json info = fs::exists(scene / "scene_gt_info.json") ? ReadJsonFile(scene / "scene_gt_info.json") : nlohmann::json::object();
    for (const auto& [im, list] : gt.items()) {
      const std::string where = (scene / "scene_gt.json").string() + ": image " + im;
      Image img;
      if (!cams.contains(im)) throw InputError((scene / "scene_camera.json").string() + ": image " + im + " is missing");
      const auto& k = cams[im].at("cam_K");
      img.camera = {k.at(0), k.at(4), k.at(2), k.at(5), 640, 480};
      char depth_name[32];
      std::snprintf(depth_name, sizeof(depth_name), "%06d.png", std::stoi(im));
      if (fs::exists(scene / "depth" / depth_name)) {
        img.depth = scene / "depth" / depth_name;
        img.depth_scale = cams[im].value("depth_scale", 1.0);
      }
      for (std::size_t i = 0; i < list.size(); ++i) {
        GtInstance g;
        g.obj_id = list[i].at("obj_id");
        g.pose = Pose(list[i].at("cam_R_m2c"), list[i].at("cam_t_m2c"), where);
        if (info.contains(im) && info[im].size() > i) g.visible = info[im][i].value("visib_fract", 1.0);
        if (!objects.count(g.obj_id)) throw InputError(where + ": obj_id " + std::to_string(g.obj_id) + " is not in models_info.json");
        img.gt.push_back(g);
      }
      images[{scene_id, std::stoi(im)}] = img;
    }
  }
  // Image width for the MSPD thresholds: BOP scales them by width / 640.
  double width = 640;
  if (fs::exists(o.gt / "camera.json")) width = ReadJsonFile(o.gt / "camera.json").value("width", 640.0);

  const auto detections = ReadDetections(o.detections);
  std::map<std::tuple<int, int, int>, std::vector<const Detection*>> groups;
  std::map<std::pair<int, int>, double> times;
  for (const auto& d : detections) {
    const std::string where = o.detections.string() + ":" + std::to_string(d.line);
    if (!images.count({d.scene_id, d.im_id})) {
      throw InputError(where + ": scene " + std::to_string(d.scene_id) + " image " + std::to_string(d.im_id) + " is not in the ground truth");
    }
    if (!objects.count(d.obj_id)) throw InputError(where + ": obj_id " + std::to_string(d.obj_id) + " is not in models_info.json");
    groups[{d.scene_id, d.im_id, d.obj_id}].push_back(&d);
    if (d.time_s >= 0) times.emplace(std::make_pair(d.scene_id, d.im_id), d.time_s);
  }

  std::map<int, Tally> tallies;
  for (const auto& [key, img] : images) {
    std::set<int> ids;
    for (const auto& g : img.gt) ids.insert(g.obj_id);
    // The groups of this image are contiguous in the map: (scene, image, object) order.
    for (auto it = groups.lower_bound({key.first, key.second, 0});
         it != groups.end() && std::get<0>(it->first) == key.first && std::get<1>(it->first) == key.second; ++it) {
      ids.insert(std::get<2>(it->first));
    }
    // The test depth, when there is one, for VSD.
    cv::Mat test_depth;
    CameraIntrinsics depth_camera = img.camera;  // the depth image's size
    if (!img.depth.empty()) {
      const cv::Mat raw = cv::imread(img.depth.string(), cv::IMREAD_ANYDEPTH);
      if (raw.empty() || raw.channels() != 1) throw InputError(img.depth.string() + ": cannot be read as a depth image");
      raw.convertTo(test_depth, CV_32F, img.depth_scale);
      depth_camera.width = raw.cols;
      depth_camera.height = raw.rows;
    }
    for (int obj : ids) {
      const ObjectInfo& oi = objects.at(obj);
      const double d = oi.metrics->model().diameter_mm;
      Tally& t = tallies[obj];
      std::vector<std::size_t> gts;
      for (std::size_t i = 0; i < img.gt.size(); ++i) {
        if (img.gt[i].obj_id == obj) gts.push_back(i);
      }
      std::vector<const Detection*> dets;
      if (auto it = groups.find({key.first, key.second, obj}); it != groups.end()) dets = it->second;
      std::stable_sort(dets.begin(), dets.end(), [](const Detection* a, const Detection* b) { return a->score > b->score; });
      std::vector<std::optional<PoseErrors>> matched(gts.size());
      std::vector<Eigen::Isometry3d> matched_pose(gts.size());
      for (const Detection* det : dets) {
        Eigen::Isometry3d est = Eigen::Isometry3d::Identity();
        est.linear() = det->R;
        est.translation() = det->t_mm;
        double best = kInf;
        std::size_t best_i = gts.size();
        PoseErrors best_e;
        for (std::size_t i = 0; i < gts.size(); ++i) {
          if (matched[i]) continue;
          const PoseErrors e = oi.metrics->Errors(est, img.gt[gts[i]].pose, img.camera);
          if (e.mssd_mm < best) {
            best = e.mssd_mm;
            best_i = i;
            best_e = e;
          }
        }
        if (best_i == gts.size()) {  // nothing left to match: a false positive
          t.det_addx.push_back(kInf);
          t.det_mspd.push_back(kInf);
          if (!img.depth.empty()) t.det_vsd.push_back(1.0);
          t.fp++;
          continue;
        }
        matched[best_i] = best_e;
        matched_pose[best_i] = est;
        if (img.gt[gts[best_i]].visible < o.min_visible) continue;  // not a target: neither counted nor held against
        const double addx = (oi.symmetric ? best_e.adds_mm : best_e.add_mm) / d;
        t.det_addx.push_back(addx);
        t.det_mspd.push_back(best_e.mspd_px * 640.0 / width);
        if (addx >= 0.1) t.fp++;
        if (det->scale && oi.model_scale > 0) t.scale.push_back(std::abs(*det->scale / oi.model_scale - 1.0));
        const double true_distance = img.gt[gts[best_i]].pose.translation().norm();
        if (true_distance > 0) t.distance.push_back(std::abs(est.translation().norm() / true_distance - 1.0));
      }
      std::vector<double> taus;
      for (int k = 1; k <= 10; ++k) taus.push_back(0.05 * k * d);
      taus.push_back(kVsdTauMm);
      for (std::size_t i = 0; i < gts.size(); ++i) {
        if (img.gt[gts[i]].visible < o.min_visible) continue;
        t.target_visible.push_back(img.gt[gts[i]].visible);
        if (!test_depth.empty()) {
          const std::vector<double> e = matched[i] ? oi.vsd->Errors(matched_pose[i], img.gt[gts[i]].pose, depth_camera, test_depth, kVsdDeltaMm, taus)
                                                   : std::vector<double>(taus.size(), 1.0);
          for (std::size_t k = 0; k < kVsdTaus; ++k) t.target_vsd[k].push_back(e[k]);
          t.target_vsd_visible.push_back(img.gt[gts[i]].visible);
          if (matched[i]) t.det_vsd.push_back(e.back());  // its detection, counted once
        }
        if (!matched[i]) {
          t.target_mssd.push_back(kInf);
          t.target_mspd.push_back(kInf);
          t.target_addx.push_back(kInf);
          continue;
        }
        const PoseErrors& e = *matched[i];
        t.target_mssd.push_back(e.mssd_mm / d);
        t.target_mspd.push_back(e.mspd_px * 640.0 / width);
        t.target_addx.push_back((oi.symmetric ? e.adds_mm : e.add_mm) / d);
        t.add.push_back(e.add_mm);
        t.adds.push_back(e.adds_mm);
        t.rot.push_back(e.rotation_deg);
        t.trans.push_back(e.translation_mm);
        const double true_distance_mm = img.gt[gts[i]].pose.translation().norm();  // BOP poses are in mm
        if (true_distance_mm > 0) t.trans_rel.push_back(e.translation_mm / true_distance_mm);
      }
    }
  }
  nlohmann::json report = {{"format", "protofind-eval"},
                           {"format_version", 1},
                           {"tool_version", kVersion},
                           {"gt", fs::absolute(o.gt).string()},
                           {"detections_file", fs::absolute(o.detections).string()},
                           {"detections_sha256", Sha256File(o.detections)},
                           {"split", split.filename().string()},
                           {"min_visible", o.min_visible},
                           {"images", images.size()}};
  Tally all;
  nlohmann::json per = nlohmann::json::object();
  for (const auto& [obj, t] : tallies) {
    per[std::to_string(obj)] = Summarise(t, images.size());
    Append(&all, t);
  }
  report["objects"] = per;
  report["overall"] = Summarise(all, images.size());
  double time = 0;
  for (const auto& [k, v] : times) time += v;
  report["overall"]["time_per_frame_s"] = times.empty() ? nlohmann::json(nullptr) : nlohmann::json(time / double(times.size()));
  if (!o.json.empty()) WriteFileAtomic(o.json, JsonText(report, 1) + "\n");
  return report;
}

std::string FormatEvalReport(const nlohmann::json& r) {
  std::ostringstream os;
  auto num = [](const nlohmann::json& v, const char* fmt) {
    if (v.is_null()) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof(buf), fmt, v.get<double>());
    return std::string(buf);
  };
  auto row = [&](const std::string& name, const nlohmann::json& s) {
    char buf[320];
    std::snprintf(buf, sizeof(buf), "%-8s %7d %7d  %6s %6s  %6s %6s  %7s %7s  %6s %6s  %7s %7s  %6s\n", name.c_str(), s["targets"].get<int>(),
                  s["detections"].get<int>(), num(s["ar_mssd"], "%.3f").c_str(), num(s["ar_mspd"], "%.3f").c_str(),
                  num(s["recall_addx_10"], "%.3f").c_str(), num(s["precision_addx_10"], "%.3f").c_str(), num(s["add_mean_mm"], "%.1f").c_str(),
                  num(s["adds_mean_mm"], "%.1f").c_str(), num(s["rotation_deg_median"], "%.2f").c_str(), num(s["rotation_deg_p90"], "%.2f").c_str(),
                  num(s["translation_mm_median"], "%.1f").c_str(), num(s["translation_mm_p90"], "%.1f").c_str(),
                  num(s["false_positives_per_frame"], "%.2f").c_str());
    os << buf;
  };
  os << "images: " << r["images"] << "\n";
  os << "object   targets    dets  AR_MSSD AR_MSPD  rec@.1d prec@.1d  ADD mm ADD-S mm  rot50  rot90  trans50 trans90  FP/frm\n";
  for (const auto& [k, v] : r["objects"].items()) row(k, v);
  row("all", r["overall"]);
  const auto& o = r["overall"];
  if (o.contains("scale_error_median")) os << "scale error: median " << num(o["scale_error_median"], "%.4f") << ", p90 " << num(o["scale_error_p90"], "%.4f") << "\n";
  if (o.contains("translation_rel_median")) {
    os << "translation error / true distance: median " << num(o["translation_rel_median"], "%.4f") << ", p90 " << num(o["translation_rel_p90"], "%.4f") << "\n";
  }
  if (o.contains("distance_error_median")) os << "distance error: median " << num(o["distance_error_median"], "%.4f") << ", p90 " << num(o["distance_error_p90"], "%.4f") << "\n";
  os << "recall at MSPD <= 10 px: " << num(o["recall_mspd_10"], "%.3f") << " (unoccluded, seen >= 95%: " << num(o["recall_mspd_10_unoccluded"], "%.3f")
     << "; 5-25% hidden: " << num(o["recall_mspd_10_occluded_5_25"], "%.3f") << "; more hidden: " << num(o["recall_mspd_10_occluded_over_25"], "%.3f")
     << "), false positives " << num(o["false_positives_mspd_10_per_100_frames"], "%.1f") << " per 100 frames\n";
  if (o.contains("ar_vsd")) {
    os << "recall at VSD < 0.3 (tau 20 mm, delta 15 mm): " << num(o["recall_vsd_03"], "%.3f") << " (unoccluded: " << num(o["recall_vsd_03_unoccluded"], "%.3f")
       << "; 5-25% hidden: " << num(o["recall_vsd_03_occluded_5_25"], "%.3f") << "; more hidden: " << num(o["recall_vsd_03_occluded_over_25"], "%.3f")
       << "), false positives " << num(o["false_positives_vsd_03_per_100_frames"], "%.1f") << " per 100 frames; AR_VSD " << num(o["ar_vsd"], "%.3f") << "\n";
  }
  os << "time per frame: " << num(o["time_per_frame_s"], "%.3f") << " s\n";
  return os.str();
}

}  // namespace protofind
