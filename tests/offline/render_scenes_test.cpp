#include "offline/scenes/render_scenes.h"

#include <gtest/gtest.h>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"
#include "common/random.h"
#include "formats/mesh_io.h"
#include "offline/database/kitchen.h"
#include "offline/scenes/scene_renderer.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

struct Scenes {
  testing::TempDir dir;
  RenderScenesOptions options;
  Scenes() {
    Rng rng(11);
    WriteMesh(dir / "mug.ply", kitchen::Build("mug", rng, 3));
    WriteMesh(dir / "bowl.obj", kitchen::Build("bowl", rng, 3));
    options.models = {(dir / "mug.ply").string(), (dir / "bowl.obj").string()};
    options.out = dir / "bop";
    options.frames = 4;
    options.noise = 0;
    options.blur_px = 0;
    options.stereo = true;
  }
};

Eigen::Matrix3d Rotation(const nlohmann::json& j) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = j.at(i).get<double>();
  return r;
}

TEST(RenderScenes, GroundTruthReprojectsOntoTheDepthMap) {
  Scenes s;
  const auto summary = RenderScenes(s.options, "test");
  EXPECT_EQ(summary.frames, 4u);
  const fs::path scene = s.options.out / "test/000001";
  const auto gt = ReadJsonFile(scene / "scene_gt.json");
  const auto cams = ReadJsonFile(scene / "scene_camera.json");
  const auto info = ReadJsonFile(scene / "scene_gt_info.json");
  const auto models = ReadJsonFile(s.options.out / "models/models_info.json");
  for (int frame = 0; frame < 4; ++frame) {
    const std::string key = std::to_string(frame);
    const auto& g = gt.at(key).at(0);
    const int obj = g.at("obj_id");
    EXPECT_EQ(obj, frame % 2 + 1) << "targets take turns";
    // The BOP model (millimetres, true size) at the ground-truth pose, rendered independently:
    // its depth must equal the dataset's depth map wherever the target is visible.
    char name[32];
    std::snprintf(name, sizeof(name), "models/obj_%06d.ply", obj);
    MeshLoadOptions mm;
    mm.units = "mm";
    mm.rest_on_plane = false;
    SceneObject o;
    o.mesh = LoadMesh(s.options.out / name, mm).mesh;
    Eigen::Isometry3d camera_from_model = Eigen::Isometry3d::Identity();
    camera_from_model.linear() = Rotation(g.at("cam_R_m2c"));
    const auto& t = g.at("cam_t_m2c");
    camera_from_model.translation() = 0.001 * Eigen::Vector3d(t.at(0), t.at(1), t.at(2));
    ASSERT_TRUE(camera_from_model.linear().isUnitary(1e-9));
    const auto& k = cams.at(key).at("cam_K");
    const CameraIntrinsics cam{k.at(0), k.at(4), k.at(2), k.at(5), 640, 480};
    std::vector<SceneObject> alone = {o};
    const RenderedImages r = SceneRenderer(std::move(alone)).Render(camera_from_model, cam, {}, 0, false);
    const cv::Mat depth = cv::imread((scene / "depth" / (std::string(6 - key.size(), '0') + key + ".png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat mask = cv::imread((scene / "mask_visib" / (std::string(6 - key.size(), '0') + key + "_000000.png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_16U);
    const double scale = cams.at(key).at("depth_scale");
    int compared = 0;
    double worst = 0;
    for (int y = 0; y < 480; ++y) {
      for (int x = 0; x < 640; ++x) {
        if (!mask.at<std::uint8_t>(y, x)) continue;
        ASSERT_GE(r.ids.at<int>(y, x), 0) << "visible target pixel (" << x << ", " << y << ") not covered by the gt pose";
        worst = std::max(worst, std::abs(depth.at<std::uint16_t>(y, x) * scale - 1000.0 * r.depth.at<float>(y, x)));
        compared++;
      }
    }
    EXPECT_GT(compared, 300) << "frame " << frame;
    EXPECT_LT(worst, 0.2) << "frame " << frame << ": depth in mm differs from the gt pose's";
    EXPECT_EQ(info.at(key).at(0).at("px_count_visib").get<int>(), compared);
    EXPECT_EQ(info.at(key).at(0).at("px_count_all").get<int>(), cv::countNonZero(r.ids >= 0));
    EXPECT_TRUE(fs::exists(scene / "rgb_right" / (std::string(6 - key.size(), '0') + key + ".png")));
  }
  EXPECT_GT(models.at("1").at("diameter").get<double>(), 50.0);
  EXPECT_FALSE(models.at("1").contains("symmetries_continuous")) << "a mug's handle breaks its symmetry";
  EXPECT_TRUE(models.at("2").contains("symmetries_continuous")) << "a bowl is symmetric about its axis";
  const double s1 = models.at("1").at("model_scale");
  EXPECT_GE(s1, 0.8);
  EXPECT_LE(s1, 1.25);
  // The stereo calibration: a rectified pair with the baseline in metres.
  cv::FileStorage fs((s.options.out / "calibration/extrinsics.yml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat p2, t;
  fs["P2"] >> p2;
  fs["T"] >> t;
  EXPECT_NEAR(t.at<double>(0), -0.06, 1e-12);
  EXPECT_NEAR(p2.at<double>(0, 3), -0.06 * 525.0, 1e-6);
}

TEST(RenderScenes, StereoDisparityIsBaselineTimesFocalOverDepth) {
  Scenes s;
  s.options.frames = 2;
  RenderScenes(s.options, "test");
  const fs::path scene = s.options.out / "test/000001";
  for (const char* stem : {"000000", "000001"}) {
    const cv::Mat dl = cv::imread((scene / "depth" / (std::string(stem) + ".png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat dr = cv::imread((scene / "depth_right" / (std::string(stem) + ".png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat ml = cv::imread((scene / "mask_visib" / (std::string(stem) + "_000000.png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat mr = cv::imread((scene / "mask_visib_right" / (std::string(stem) + "_000000.png")).string(), cv::IMREAD_UNCHANGED);
    int checked = 0, agree = 0;
    for (int y = 0; y < 480; y += 2) {
      for (int x = 0; x < 640; x += 2) {
        if (!ml.at<std::uint8_t>(y, x)) continue;
        const double z_m = dl.at<std::uint16_t>(y, x) * 1e-4;
        const double xr = x - 0.06 * 525.0 / z_m;  // rectified pair: same row, shifted by B f / z
        const int xi = int(std::lround(xr));
        if (xi < 1 || xi >= 639) continue;
        checked++;
        // The same surface point, seen from the right camera: the target, at the same depth.
        bool found = false;
        for (int dx = -1; dx <= 1 && !found; ++dx) {
          found = mr.at<std::uint8_t>(y, xi + dx) && std::abs(dr.at<std::uint16_t>(y, xi + dx) * 1e-4 - z_m) < 0.004;
        }
        agree += found;
      }
    }
    ASSERT_GT(checked, 100);
    EXPECT_GT(double(agree) / checked, 0.95) << stem << ": " << agree << " of " << checked;
  }
}

TEST(RenderScenes, OcclusionLevelsMatchTheRequestedOnes) {
  Scenes s;
  s.options.frames = 8;
  s.options.stereo = false;
  s.options.clutter = 0;
  s.options.occlusion = 0.6;
  RenderScenes(s.options, "test");
  const auto info = ReadJsonFile(s.options.out / "test/000001/scene_gt_info.json");
  int close = 0;
  for (const auto& [im, list] : info.items()) {
    const double requested = list[0]["occlusion_requested"], seen = 1.0 - list[0]["visib_fract"].get<double>();
    close += std::abs(requested - seen) < 0.12;
  }
  EXPECT_GE(close, 6) << info.dump();
}

TEST(RenderScenes, SameSeedSameFramesAndOcclusionHides) {
  Scenes a, b;
  a.options.frames = b.options.frames = 3;
  a.options.stereo = b.options.stereo = false;
  a.options.occlusion = b.options.occlusion = 0.7;
  b.options.out = b.dir / "bop";
  RenderScenes(a.options, "test");
  RenderScenes(b.options, "test");
  for (const char* f : {"test/000001/rgb/000002.png", "test/000001/scene_gt.json", "test/000001/depth/000001.png"}) {
    EXPECT_EQ(ReadFileBytes(a.options.out / f), ReadFileBytes(b.options.out / f)) << f;
  }
  b.options.seed = 2;
  const auto s = RenderScenes(b.options, "test");
  EXPECT_NE(ReadFileBytes(a.options.out / "test/000001/scene_gt.json"), ReadFileBytes(b.options.out / "test/000001/scene_gt.json"));
  EXPECT_LT(s.mean_visible, 0.95) << "an occluder of up to 70% hides some of the target";
}

// depth_sensor/: the exact depth with noise of depth_noise z^2 and pixels beside depth edges lost;
// the same bytes for the same seed; depth/ as without it.
TEST(RenderScenes, SensorDepthIsTheExactOneWithNoiseAndHolesAtEdges) {
  Scenes a, b;
  a.options.frames = b.options.frames = 2;
  a.options.stereo = b.options.stereo = false;
  a.options.depth_noise = 0.005;
  b.options.out = b.dir / "bop";
  RenderScenes(a.options, "test");
  RenderScenes(b.options, "test");
  EXPECT_FALSE(fs::exists(b.options.out / "test/000001/depth_sensor"));
  EXPECT_EQ(ReadFileBytes(a.options.out / "test/000001/depth/000001.png"), ReadFileBytes(b.options.out / "test/000001/depth/000001.png"));
  const cv::Mat exact = cv::imread((a.options.out / "test/000001/depth/000001.png").string(), cv::IMREAD_ANYDEPTH);
  const cv::Mat sensor = cv::imread((a.options.out / "test/000001/depth_sensor/000001.png").string(), cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(sensor.type(), CV_16UC1);
  ASSERT_EQ(sensor.size(), exact.size());
  cv::Mat e, hi, lo;
  exact.convertTo(e, CV_32F, 1e-4);  // metres (0.1 mm units)
  cv::dilate(e, hi, cv::Mat());
  cv::erode(e, lo, cv::Mat());
  double sum2 = 0;
  int flat = 0, edge = 0, lost_at_edges = 0, lost_elsewhere = 0;
  for (int y = 0; y < e.rows; ++y)
    for (int x = 0; x < e.cols; ++x) {
      const float z = e.at<float>(y, x);
      if (z <= 0) continue;
      const bool by_edge = hi.at<float>(y, x) - lo.at<float>(y, x) > 0.02;
      const double s = sensor.at<std::uint16_t>(y, x) * 1e-4;
      if (by_edge) {
        edge++;
        lost_at_edges += s == 0;
      } else if (s == 0) {
        lost_elsewhere++;
      } else {
        const double n = (s - z) / (0.005 * z * z);
        sum2 += n * n;
        flat++;
      }
    }
  ASSERT_GT(flat, 10000);
  EXPECT_NEAR(std::sqrt(sum2 / flat), 1.0, 0.05);  // the noise in units of its sigma
  ASSERT_GT(edge, 100);
  EXPECT_NEAR(double(lost_at_edges) / edge, 0.5, 0.1);
  EXPECT_EQ(lost_elsewhere, 0);
  Scenes c;
  c.options.frames = 2;
  c.options.stereo = false;
  c.options.depth_noise = 0.005;
  RenderScenes(c.options, "test");
  EXPECT_EQ(ReadFileBytes(a.options.out / "test/000001/depth_sensor/000001.png"), ReadFileBytes(c.options.out / "test/000001/depth_sensor/000001.png"));
  c.options.depth_noise = 0.2;
  EXPECT_THROW(c.options.Check(), Error);
}

TEST(RenderScenes, BadInputIsRefused) {
  Scenes s;
  const std::string pf = testing::Protofind() + " --log-level warn render-scenes --out " + (s.dir / "x").string();
  auto r = testing::RunCommand(pf + " --models " + (s.dir / "none.ply").string());
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("none.ply"), std::string::npos);
  r = testing::RunCommand(pf + " --models " + (s.dir / "mug.ply").string() + " --size 640");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = testing::RunCommand(pf + " --models " + (s.dir / "mug.ply").string() + " --frames 2 --size 320x240 --grey");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const cv::Mat g = cv::imread((s.dir / "x/test/000001/gray/000001.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(g.cols, 320);
  EXPECT_EQ(g.channels(), 1);
}

}  // namespace
}  // namespace protofind
