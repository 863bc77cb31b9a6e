#include "offline/scenes/render_scenes.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/error.h"
#include "common/files.h"
#include "common/hash.h"
#include "common/json_file.h"
#include "common/log.h"
#include "common/progress.h"
#include "common/random.h"
#include "common/version.h"
#include "formats/calibration.h"
#include "formats/mesh_io.h"
#include "formats/pose_range_io.h"
#include "offline/align/surface_distance.h"
#include "offline/database/kitchen.h"
#include "offline/database/shapes.h"
#include "offline/render/thumbnail.h"
#include "offline/scenes/scene_renderer.h"
#include "offline/sources/fetch.h"
#include "offline/sources/load_options.h"

namespace fs = std::filesystem;

namespace protofind {

void RenderScenesOptions::Check() const {
  if (models.empty()) throw UsageError("--models: at least one model (a manifest, a folder or mesh files) is required");
  if (out.empty()) throw UsageError("--out: the dataset folder is required");
  if (frames < 1 || frames > 1000000) throw UsageError("--frames: must be in [1, 1000000]");
  if (!(baseline_m > 0 && baseline_m < 10)) throw UsageError("--baseline: must be in (0, 10) metres");
  if (width < 0 || height < 0 || (width == 0) != (height == 0)) throw UsageError("--size: give both width and height (> 0)");
  if (clutter < 0 || clutter > 20) throw UsageError("--clutter: must be in [0, 20]");
  if (!(occlusion >= 0 && occlusion <= 0.9)) throw UsageError("--occlusion: must be in [0, 0.9]");
  if (!(scale_min > 0 && scale_max >= scale_min && scale_max < 10)) throw UsageError("--scale-range: needs 0 < min <= max < 10");
  if (!(noise >= 0 && noise < 0.5)) throw UsageError("--noise: must be in [0, 0.5)");
  if (!(blur_px >= 0 && blur_px < 10)) throw UsageError("--blur: must be in [0, 10) pixels");
  if (!(depth_noise >= 0 && depth_noise < 0.1)) throw UsageError("--depth-noise: must be in [0, 0.1) (metres of standard deviation at 1 m)");
  if (!(max_offset >= 0 && max_offset <= 0.45)) throw UsageError("--max-offset: must be in [0, 0.45]");
}

namespace {

struct Target {
  std::string name, file, sha256;
  Mesh mesh;           // true size, metres, resting on z = 0
  double scale = 1;    // true size / model file size
  double diameter = 0;
  bool symmetric = false;
};

std::vector<std::pair<fs::path, nlohmann::json>> ListModels(const std::vector<std::string>& inputs) {
  std::vector<std::pair<fs::path, nlohmann::json>> out;
  for (const std::string& in : inputs) {
    const fs::path p = in;
    std::error_code ec;
    if (fs::is_directory(p, ec) && fs::exists(p / "manifest.json")) {
      const auto manifest = ReadModelManifest(p / "manifest.json");
      for (const auto& e : manifest["models"]) out.emplace_back(p / e["file"].get<std::string>(), e);
    } else if (p.extension() == ".json") {
      const auto manifest = ReadModelManifest(p);
      for (const auto& e : manifest["models"]) out.emplace_back(p.parent_path() / e["file"].get<std::string>(), e);
    } else if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (const auto& f : fs::directory_iterator(p)) {
        if (f.is_regular_file() && IsMeshFileExtension(f.path().extension().string())) files.push_back(f.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) out.emplace_back(f, nlohmann::json::object());
    } else {
      out.emplace_back(p, nlohmann::json::object());
    }
  }
  if (out.empty()) throw InputError("--models: no model files found in " + inputs.front());
  return out;
}

double Diameter(const Mesh& m) {
  const std::size_t n = m.vertices.size();
  const std::size_t stride = std::max<std::size_t>(1, n / 6000);
  double best = 0;
  for (std::size_t i = 0; i < n; i += stride)
    for (std::size_t j = i + stride; j < n; j += stride) best = std::max(best, (m.vertices[i] - m.vertices[j]).squaredNorm());
  return std::sqrt(best);
}

// Rotationally symmetric about the vertical axis through the box centre: turning the model by
// a few odd angles moves its surface by under 3% of its size (faceted lathes count).
bool SymmetricAboutZ(const Mesh& m, double diameter) {
  const SurfaceDistance distance(m);
  const Eigen::Vector3d c = BoundingBox(m).center();
  for (double angle : {0.61, 1.57, 2.49}) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    double worst = 0;
    for (std::size_t i = 0; i < m.vertices.size(); i += std::max<std::size_t>(1, m.vertices.size() / 500)) {
      const Eigen::Vector3d v = m.vertices[i] - c;
      worst = std::max(worst, distance(c + r * v));
    }
    if (worst > 0.03 * diameter) return false;
  }
  return true;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& at) {
  const Eigen::Vector3d forward = (at - eye).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(forward.dot(up)) > 1 - 1e-9) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = forward.cross(up).normalized();
  const Eigen::Vector3d y = forward.cross(x);
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear() << x, y, forward;
  world_from_camera.translation() = eye;
  return world_from_camera;
}

nlohmann::json RowMajor(const Eigen::Matrix3d& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) j.push_back(m(r, c));
  return j;
}


// The exact depth (metres) as an RGB-D camera writes it (RenderScenesOptions::depth_noise), in
// units of `scale` mm, 16-bit.
cv::Mat SensorDepth(const cv::Mat& depth_m, double noise, std::uint64_t seed, double scale_mm) {
  cv::Mat high, low;
  cv::dilate(depth_m, high, cv::Mat());
  cv::erode(depth_m, low, cv::Mat());
  cv::RNG rng(seed);
  cv::Mat out(depth_m.size(), CV_16U, cv::Scalar(0));
  for (int y = 0; y < depth_m.rows; ++y) {
    for (int x = 0; x < depth_m.cols; ++x) {
      const double z = depth_m.at<float>(y, x);
      const bool by_edge = high.at<float>(y, x) - low.at<float>(y, x) > 0.02;
      const double lose = rng.uniform(0.0, 1.0), n = rng.gaussian(1.0);  // drawn for every pixel: the same noise whatever is lost
      if (z <= 0 || (by_edge && lose < 0.5)) continue;
      out.at<std::uint16_t>(y, x) = cv::saturate_cast<std::uint16_t>((z + noise * z * z * n) * 1000 / scale_mm);
    }
  }
  return out;
}

// Linear colour -> what a camera writes: blur, noise, gamma, 8 bit.
cv::Mat Develop(const cv::Mat& linear, const RenderScenesOptions& o, std::uint64_t seed, bool grey) {
  cv::Mat img = linear.clone();
  if (o.blur_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), o.blur_px);
  cv::pow(cv::max(img, 0.0), 1.0 / 2.2, img);
  if (o.noise > 0) {
    cv::Mat noise(img.size(), img.type());
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, o.noise);
    img += noise;
  }
  cv::Mat out;
  img.convertTo(out, CV_8UC3, 255.0);
  if (grey) cv::cvtColor(out, out, cv::COLOR_BGR2GRAY);
  return out;
}

void WriteCalibration(const fs::path& dir, const CameraIntrinsics& k, bool stereo, double baseline_m) {
  EnsureDirectory(dir);
  const cv::Mat K = CameraMatrix(k);
  const cv::Mat D = cv::Mat::zeros(1, 5, CV_64F);
  auto write = [&](const fs::path& path, auto&& body) {
    AtomicOutput out(path);
    {
      cv::FileStorage fs(out.temp_path().string() + ".yml", cv::FileStorage::WRITE);
      if (!fs.isOpened()) throw OutputError(path.string() + ": cannot write");
      body(fs);
    }
    fs::rename(out.temp_path().string() + ".yml", out.temp_path());
    out.Commit();
  };
  write(dir / "camera.yml", [&](cv::FileStorage& fs) {
    fs << "image_width" << k.width << "image_height" << k.height << "camera_matrix" << K << "distortion_coefficients" << D;
  });
  if (!stereo) return;
  // A rectified pair: the right camera is the left one moved by the baseline along its x axis.
  const cv::Mat R = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat T = (cv::Mat_<double>(3, 1) << -baseline_m, 0, 0);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K, D, K, D, cv::Size(k.width, k.height), R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0);
  write(dir / "intrinsics.yml", [&](cv::FileStorage& fs) { fs << "M1" << K << "D1" << D << "M2" << K << "D2" << D; });
  write(dir / "extrinsics.yml", [&](cv::FileStorage& fs) {
    fs << "R" << R << "T" << T << "R1" << R1 << "R2" << R2 << "P1" << P1 << "P2" << P2 << "Q" << Q;
    fs << "units" << "m";
  });
}

PoseRange DefaultRange() {
  PoseRange r;
  r.longitude_min_rad = -M_PI;
  r.longitude_max_rad = M_PI;
  r.latitude_min_rad = 15 * M_PI / 180;
  r.latitude_max_rad = 55 * M_PI / 180;
  r.roll_min_rad = -10 * M_PI / 180;
  r.roll_max_rad = 10 * M_PI / 180;
  r.distance_min_m = 0.5;
  r.distance_max_m = 1.2;
  r.camera = {525, 525, 319.5, 239.5, 640, 480};
  return r;
}

}  // namespace

RenderScenesSummary RenderScenes(const RenderScenesOptions& o, const std::string& command_line) {
  o.Check();
  const auto start = std::chrono::steady_clock::now();
  PoseRange range = o.pose_range.empty() ? DefaultRange() : ReadPoseRange(o.pose_range);
  CameraIntrinsics cam = range.camera;
  if (o.width > 0) {
    const double sx = double(o.width) / cam.width, sy = double(o.height) / cam.height;
    cam = {cam.fx * sx, cam.fy * sy, (cam.cx + 0.5) * sx - 0.5, (cam.cy + 0.5) * sy - 0.5, o.width, o.height};
  }

  // The targets at their true size: the real object is not the size of its model file.
  std::vector<Target> targets;
  Rng scale_rng(o.seed * 7919 + 1);
  for (const auto& [file, entry] : ListModels(o.models)) {
    Target t;
    t.file = fs::absolute(file).lexically_normal().string();
    t.name = entry.value("name", file.stem().string());
    LoadedMesh loaded = LoadMesh(file, entry.empty() ? MeshLoadOptions{} : ManifestLoadOptions(entry));
    t.sha256 = Sha256File(file);
    t.scale = scale_rng.Uniform(o.scale_min, o.scale_max);
    t.mesh = loaded.mesh;
    for (auto& v : t.mesh.vertices) v *= t.scale;
    t.diameter = Diameter(t.mesh);
    t.symmetric = SymmetricAboutZ(t.mesh, t.diameter);
    targets.push_back(std::move(t));
  }

  const fs::path scene_dir = o.out / "test" / "000001";
  const std::string image_kind = o.grey ? "gray" : "rgb";
  for (const std::string& sub : {image_kind, std::string("depth"), std::string("mask_visib")}) EnsureDirectory(scene_dir / sub);
  if (o.depth_noise > 0) EnsureDirectory(scene_dir / "depth_sensor");
  if (o.stereo) {
    for (const std::string& sub : {image_kind + "_right", std::string("depth_right"), std::string("mask_visib_right")}) EnsureDirectory(scene_dir / sub);
  }
  EnsureDirectory(o.out / "models");

  nlohmann::json models_info = nlohmann::json::object();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const Target& t = targets[i];
    char name[32];
    std::snprintf(name, sizeof(name), "obj_%06zu.ply", i + 1);
    MeshWriteOptions mm;
    mm.metres_per_unit = 0.001;
    WriteMesh(o.out / "models" / name, t.mesh, mm);
    const AxisBox box = BoundingBox(t.mesh);
    nlohmann::json info = {{"diameter", 1000 * t.diameter},
                           {"min_x", 1000 * box.min.x()}, {"min_y", 1000 * box.min.y()}, {"min_z", 1000 * box.min.z()},
                           {"size_x", 1000 * box.size().x()}, {"size_y", 1000 * box.size().y()}, {"size_z", 1000 * box.size().z()},
                           {"model_file", t.file}, {"model_sha256", t.sha256}, {"model_name", t.name}, {"model_scale", t.scale}};
    if (t.symmetric) {
      const Eigen::Vector3d c = box.center();
      info["symmetries_continuous"] = {{{"axis", {0, 0, 1}}, {"offset", {1000 * c.x(), 1000 * c.y(), 0.0}}}};
    }
    models_info[std::to_string(i + 1)] = info;
  }
  WriteFileAtomic(o.out / "models" / "models_info.json", JsonText(models_info, 1) + "\n");
  constexpr double kDepthScale = 0.1;  // depth_mm = value * 0.1: up to 6.5 m in 16 bits
  WriteFileAtomic(o.out / "camera.json", JsonText(nlohmann::json{{"fx", cam.fx}, {"fy", cam.fy}, {"cx", cam.cx}, {"cy", cam.cy},
                                                        {"width", cam.width}, {"height", cam.height}, {"depth_scale", kDepthScale}}, 1) + "\n");
  WriteCalibration(o.out / "calibration", cam, o.stereo, o.baseline_m);

  nlohmann::json scene_camera = nlohmann::json::object(), scene_gt = nlohmann::json::object(), scene_gt_info = nlohmann::json::object();
  RenderScenesSummary summary;
  summary.models = targets.size();
  Progress progress("render-scenes", std::size_t(o.frames));
  const auto& other_kinds = kitchen::OtherShapes();
  for (int frame = 0; frame < o.frames; ++frame) {
    Rng rng(o.seed * 1000003ull + std::uint64_t(frame) * 7919ull + 17);
    const std::size_t ti = std::size_t(frame) % targets.size();
    const Target& target = targets[ti];
    const int target_id = int(ti) + 1;
    const AxisBox tbox = BoundingBox(target.mesh);
    const Eigen::Vector3d centre_obj = tbox.center();
    double target_radius = 0;
    for (const auto& v : target.mesh.vertices) target_radius = std::max(target_radius, (v - centre_obj).head<2>().norm());

    // The target at the world origin, turned by the longitude's complement: the camera then sits
    // at the sampled longitude in the object's frame.
    const double lon = rng.Uniform(range.longitude_min_rad, range.longitude_max_rad);
    const double lat = rng.Uniform(range.latitude_min_rad, range.latitude_max_rad);
    const double dist = std::exp(rng.Uniform(std::log(range.distance_min_m), std::log(range.distance_max_m)));
    const double roll = rng.Uniform(range.roll_min_rad, range.roll_max_rad);
    const double yaw = rng.Uniform(-M_PI, M_PI);
    Eigen::Isometry3d world_from_target = Eigen::Isometry3d::Identity();
    world_from_target.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    world_from_target.translation() = Eigen::Vector3d(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1), 0.0);
    const Eigen::Vector3d centre = world_from_target * centre_obj;
    const Eigen::Vector3d dir_obj(std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat));
    const Eigen::Vector3d eye = centre + world_from_target.linear() * (dist * dir_obj);
    Eigen::Isometry3d world_from_camera = LookAt(eye, centre);
    // Look past the object so that it is not always in the middle, then roll.
    const double du = rng.Uniform(-o.max_offset, o.max_offset) * cam.width, dv = rng.Uniform(-o.max_offset, o.max_offset) * cam.height;
    const Eigen::Vector3d n = Eigen::Vector3d(du / cam.fx, dv / cam.fy, 1.0).normalized();
    world_from_camera.linear() = world_from_camera.linear() * Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                 Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();

    std::vector<SceneObject> objects;
    SceneObject table;
    table.mesh = shapes::Box({0, 0, -0.02}, {1.6, 1.6, 0.04});
    table.albedo = {0.55f + 0.2f * float(rng.Uniform()), 0.4f, 0.25f};
    table.texture = 1;
    table.texture_scale_m = 0.02;
    table.id = 0;
    objects.push_back(table);
    SceneObject t;
    t.mesh = target.mesh;
    t.world_from_object = world_from_target;
    t.albedo = {0.45f + 0.5f * float(rng.Uniform()), 0.45f + 0.5f * float(rng.Uniform()), 0.45f + 0.5f * float(rng.Uniform())};
    t.texture = 0;
    t.texture_scale_m = 0.004 + 0.01 * rng.Uniform();
    t.id = target_id;
    objects.push_back(t);
    // Clutter around the target, out of the way between it and the camera.
    const Eigen::Vector2d to_camera = (eye - centre).head<2>().normalized();
    std::vector<std::pair<Eigen::Vector2d, double>> placed = {{centre.head<2>(), target_radius}};
    for (int c = 0; c < o.clutter; ++c) {
      SceneObject s;
      Rng shape_rng(rng.Next());
      s.mesh = kitchen::Build(other_kinds[rng.Below(other_kinds.size())], shape_rng, 2);
      const AxisBox b = BoundingBox(s.mesh);
      const double size = std::max(b.size().x(), b.size().y());
      const double want = 0.06 + 0.12 * rng.Uniform();
      for (auto& v : s.mesh.vertices) v = (v - Eigen::Vector3d(b.center().x(), b.center().y(), b.min.z())) * (want / std::max(1e-6, size));
      const double r = 0.5 * want * std::sqrt(2.0);
      for (int attempt = 0; attempt < 50; ++attempt) {
        const double a = rng.Uniform(-M_PI, M_PI), d = rng.Uniform(target_radius + r + 0.03, 0.5);
        const Eigen::Vector2d p = centre.head<2>() + d * Eigen::Vector2d(std::cos(a), std::sin(a));
        if ((p - centre.head<2>()).normalized().dot(to_camera) > 0.6) continue;
        bool free = std::abs(p.x()) < 0.75 && std::abs(p.y()) < 0.75;
        for (const auto& [q, rq] : placed) free = free && (p - q).norm() > r + rq + 0.01;
        if (!free) continue;
        s.world_from_object = Eigen::Isometry3d::Identity();
        s.world_from_object.linear() = Eigen::AngleAxisd(rng.Uniform(-M_PI, M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
        s.world_from_object.translation() = Eigen::Vector3d(p.x(), p.y(), 0.0);
        s.albedo = {0.3f + 0.6f * float(rng.Uniform()), 0.3f + 0.6f * float(rng.Uniform()), 0.3f + 0.6f * float(rng.Uniform())};
        s.texture = int(rng.Below(3)) == 2 ? 2 : 0;
        s.texture_scale_m = 0.01;
        s.id = 1000 + c;
        objects.push_back(std::move(s));
        placed.emplace_back(p, r);
        break;
      }
    }
    // The occluder: a box between the camera and the target, moved sideways until it hides about
    // the chosen share of the target (measured on a quarter-size id image).
    double requested_occlusion = 0;
    if (o.occlusion > 0) {
      const double want = rng.Uniform(0.0, o.occlusion);
      requested_occlusion = want;
      const double ground = (eye - centre).head<2>().norm();
      const Eigen::Vector2d side(-to_camera.y(), to_camera.x());
      const double gap = std::min(0.35 * ground, target_radius + 0.04);
      const Eigen::Vector2d base = centre.head<2>() + to_camera * gap;
      // Tall enough to reach into the line of sight over the gap: the camera looks down at it.
      const double height = tbox.size().z() * (0.7 + 0.4 * rng.Uniform()) + gap * std::tan(lat);
      SceneObject occ;
      occ.mesh = shapes::Box({0, 0, 0.5 * height}, {0.03, 2.2 * target_radius, height});
      occ.albedo = {0.35f, 0.5f + 0.3f * float(rng.Uniform()), 0.7f};
      occ.texture = 2;
      occ.texture_scale_m = 0.015;
      occ.id = 999;
      const CameraIntrinsics quarter = {cam.fx / 4, cam.fy / 4, (cam.cx + 0.5) / 4 - 0.5, (cam.cy + 0.5) / 4 - 0.5, std::max(1, cam.width / 4),
                                        std::max(1, cam.height / 4)};
      SceneRenderer alone({t});
      const int all = cv::countNonZero(alone.Render(camera_from_world, quarter, {}, 0, false).ids == target_id);
      double best_error = 1e9;
      Eigen::Isometry3d best = Eigen::Isometry3d::Identity();
      for (int k = 0; k <= 32 && all > 0; ++k) {
        const double offset = (k / 16.0 - 1.0) * 2.5 * target_radius;
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.linear() = Eigen::AngleAxisd(std::atan2(to_camera.y(), to_camera.x()), Eigen::Vector3d::UnitZ()).toRotationMatrix();
        const Eigen::Vector2d p = base + side * offset;
        pose.translation() = Eigen::Vector3d(p.x(), p.y(), 0.0);
        occ.world_from_object = pose;
        std::vector<SceneObject> two = {t, occ};
        const int seen = cv::countNonZero(SceneRenderer(std::move(two)).Render(camera_from_world, quarter, {}, 0, false).ids == target_id);
        const double error = std::abs((1.0 - double(seen) / all) - want);
        if (error < best_error) {
          best_error = error;
          best = pose;
        }
      }
      occ.world_from_object = best;
      objects.push_back(occ);
    }
    // Lights: a key light from above and to one side, two weaker fills.
    std::vector<Light> lights;
    const double key = rng.Uniform(-M_PI, M_PI);
    lights.push_back({Eigen::Vector3d(std::cos(key), std::sin(key), 1.6 + rng.Uniform()), 0.75});
    lights.push_back({Eigen::Vector3d(std::cos(key + 2.2), std::sin(key + 2.2), 0.8), 0.3});
    lights.push_back({Eigen::Vector3d(std::cos(key - 2.0), std::sin(key - 2.0), 2.5), 0.2});

    const SceneRenderer scene(objects);
    const RenderedImages left = scene.Render(camera_from_world, cam, lights);
    const cv::Mat target_alone = SceneRenderer({t}).Render(camera_from_world, cam, {}, 0, false).ids == target_id;
    char stem[32];
    std::snprintf(stem, sizeof(stem), "%06d", frame);
    WritePng(scene_dir / image_kind / (std::string(stem) + ".png"), Develop(left.colour, o, o.seed * 31 + std::uint64_t(frame), o.grey));
    cv::Mat depth16;
    left.depth.convertTo(depth16, CV_16U, 1000.0 / kDepthScale);
    WritePng(scene_dir / "depth" / (std::string(stem) + ".png"), depth16);
    if (o.depth_noise > 0) {
      WritePng(scene_dir / "depth_sensor" / (std::string(stem) + ".png"), SensorDepth(left.depth, o.depth_noise, o.seed * 131 + std::uint64_t(frame), kDepthScale));
    }
    const cv::Mat visible = left.ids == target_id;
    WritePng(scene_dir / "mask_visib" / (std::string(stem) + "_000000.png"), visible);
    if (o.stereo) {
      Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
      right_from_left.translation() = Eigen::Vector3d(-o.baseline_m, 0, 0);
      const RenderedImages right = scene.Render(right_from_left * camera_from_world, cam, lights);
      WritePng(scene_dir / (image_kind + "_right") / (std::string(stem) + ".png"),
                 Develop(right.colour, o, o.seed * 31 + std::uint64_t(frame) + 0x5bd1e995ull, o.grey));
      cv::Mat right16;
      right.depth.convertTo(right16, CV_16U, 1000.0 / kDepthScale);
      WritePng(scene_dir / "depth_right" / (std::string(stem) + ".png"), right16);
      WritePng(scene_dir / "mask_visib_right" / (std::string(stem) + "_000000.png"), cv::Mat(right.ids == target_id));
    }

    const Eigen::Isometry3d camera_from_target = camera_from_world * world_from_target;
    const Eigen::Vector3d t_mm = 1000 * camera_from_target.translation();
    scene_gt[std::to_string(frame)] = {{{"cam_R_m2c", RowMajor(camera_from_target.linear())}, {"cam_t_m2c", {t_mm.x(), t_mm.y(), t_mm.z()}},
                                        {"obj_id", target_id}}};
    const Eigen::Vector3d tw = 1000 * camera_from_world.translation();
    nlohmann::json sc = {{"cam_K", {cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0}},
                         {"depth_scale", kDepthScale},
                         {"cam_R_w2c", RowMajor(camera_from_world.linear())},
                         {"cam_t_w2c", {tw.x(), tw.y(), tw.z()}}};
    if (o.stereo) sc["baseline_mm"] = 1000 * o.baseline_m;
    scene_camera[std::to_string(frame)] = sc;
    const int px_all = cv::countNonZero(target_alone), px_visib = cv::countNonZero(visible);
    auto bbox = [](const cv::Mat& mask) {
      const cv::Rect r = cv::boundingRect(mask);
      return r.area() > 0 ? nlohmann::json{r.x, r.y, r.width, r.height} : nlohmann::json{-1, -1, -1, -1};
    };
    const double fract = px_all > 0 ? double(px_visib) / px_all : 0.0;
    scene_gt_info[std::to_string(frame)] = {{{"bbox_obj", bbox(target_alone)}, {"bbox_visib", bbox(visible)}, {"px_count_all", px_all},
                                             {"px_count_valid", px_all}, {"px_count_visib", px_visib}, {"visib_fract", fract},
                                             {"occlusion_requested", requested_occlusion}}};
    summary.mean_visible += fract;
    summary.frames++;
    progress.Tick();
  }
  progress.Finish();
  summary.mean_visible /= std::max<std::size_t>(1, summary.frames);
  WriteFileAtomic(scene_dir / "scene_camera.json", JsonText(scene_camera, 1) + "\n");
  WriteFileAtomic(scene_dir / "scene_gt.json", JsonText(scene_gt, 1) + "\n");
  WriteFileAtomic(scene_dir / "scene_gt_info.json", JsonText(scene_gt_info, 1) + "\n");
  nlohmann::json made = {{"format", "protofind-scenes"}, {"format_version", 1}, {"tool_version", kVersion}, {"command_line", command_line},
                         {"seed", o.seed}, {"frames", o.frames}, {"stereo", o.stereo}, {"baseline_m", o.baseline_m},
                         {"pose_range", range.ToJson()}, {"camera", cam.ToJson()}, {"clutter", o.clutter}, {"occlusion", o.occlusion},
                         {"scale_range", {o.scale_min, o.scale_max}}, {"noise", o.noise}, {"blur_px", o.blur_px}, {"depth_noise", o.depth_noise}};
  if (!o.pose_range.empty()) made["pose_range_sha256"] = Sha256File(o.pose_range);
  WriteFileAtomic(o.out / "made_with.json", JsonText(made, 1) + "\n");
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace protofind
