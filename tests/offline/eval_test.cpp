#include "offline/eval/evaluate.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"
#include "common/random.h"
#include "formats/detections.h"
#include "formats/mesh_io.h"
#include "offline/database/kitchen.h"
#include "offline/eval/pose_metrics.h"
#include "offline/eval/vsd.h"
#include "offline/scenes/scene_renderer.h"
#include "offline/views/view_sampling.h"
#include "offline/scenes/render_scenes.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

const CameraIntrinsics kCam{500, 500, 320, 240, 640, 480};

Eigen::Isometry3d At(double z_mm) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(0, 0, z_mm);
  return p;
}

TEST(PoseMetrics, KnownAnswers) {
  // A flat square facing the camera (all points at one depth) and an asymmetric point set.
  ModelForMetrics square;
  for (double x : {-50.0, 50.0})
    for (double y : {-50.0, 50.0}) square.points_mm.emplace_back(x, y, 0);
  square.diameter_mm = std::sqrt(2.0) * 100;
  const PoseMetrics flat(square);
  const auto zero = flat.Errors(At(1000), At(1000), kCam);
  EXPECT_EQ(zero.mssd_mm, 0);
  EXPECT_EQ(zero.mspd_px, 0);
  EXPECT_EQ(zero.add_mm, 0);
  EXPECT_EQ(zero.rotation_deg, 0);
  // A sideways shift of 6 mm at 1 m with f = 500 moves every projection by 3 pixels.
  Eigen::Isometry3d shifted = At(1000);
  shifted.translation().x() += 6;
  const auto s = flat.Errors(shifted, At(1000), kCam);
  EXPECT_NEAR(s.mspd_px, 3.0, 1e-9);
  EXPECT_NEAR(s.mssd_mm, 6.0, 1e-9);
  EXPECT_NEAR(s.add_mm, 6.0, 1e-9);
  EXPECT_NEAR(s.translation_mm, 6.0, 1e-9);

  // A cylinder about z: turning it about its axis costs nothing once the symmetry is known.
  ModelForMetrics cyl;
  for (int i = 0; i < 64; ++i) {
    const double a = 2 * M_PI * i / 64;
    for (double z : {0.0, 120.0}) cyl.points_mm.emplace_back(40 * std::cos(a), 40 * std::sin(a), z);
  }
  cyl.diameter_mm = std::hypot(80.0, 120.0);
  ModelForMetrics plain = cyl;
  cyl.symmetries = DiscretiseContinuousSymmetry({0, 0, 1}, {0, 0, 0}, cyl.points_mm, cyl.diameter_mm);
  EXPECT_GT(cyl.symmetries.size(), 100u);
  Eigen::Isometry3d turned = At(800);
  turned.linear() = Eigen::AngleAxisd(2 * M_PI * 17 / 64, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto sym = PoseMetrics(cyl).Errors(turned, At(800), kCam);
  EXPECT_LT(sym.mssd_mm, 0.01 * cyl.diameter_mm) << "within the 1% discretisation";
  EXPECT_LT(sym.rotation_deg, 2.0);
  EXPECT_NEAR(sym.adds_mm, 0.0, 1e-6) << "ADD-S: every point lands on a model point";
  const auto asym = PoseMetrics(plain).Errors(turned, At(800), kCam);
  EXPECT_GT(asym.mssd_mm, 50.0);
  EXPECT_NEAR(asym.rotation_deg, 360.0 * 17 / 64, 1e-6);
}

TEST(PoseMetrics, VsdForgivesWhatTheViewHidesAndMspdDoesNot) {
  // A mug seen from the side away from its handle (on +x, the body round the z axis): turned
  // 25 degrees about its axis it shows the same surface; turned round, its handle faces the camera.
  Rng rng(3);
  const Mesh mug = kitchen::Build("mug", rng, 3);
  ViewPose view;
  view.longitude_rad = M_PI;
  view.latitude_rad = 0.35;
  view.distance_m = 0.5;
  const CameraIntrinsics cam{525, 525, 319.5, 239.5, 640, 480};
  Eigen::Isometry3d truth = view.camera_from_object();
  std::vector<SceneObject> objects(1);
  objects[0].mesh = mug;
  const cv::Mat test_depth = SceneRenderer(std::move(objects)).Render(truth, cam, {}, 0.0, false).depth * 1000.0;
  truth.translation() *= 1000.0;  // mm
  // The body's axis: the mesh comes centred on its bounding box, the handle reaching out on +x.
  Eigen::Vector3d lo = mug.vertices.front(), hi = lo;
  for (const auto& v : mug.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Eigen::Vector3d axis_mm(1000.0 * (lo.x() + 0.5 * (hi.y() - lo.y())), 0, 0);
  auto turned = [&](double deg) {
    Eigen::Isometry3d t = truth;
    t.translate(axis_mm);
    t.rotate(Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
    t.translate(-axis_mm);
    return t;
  };
  ModelForMetrics m;
  for (const auto& v : mug.vertices) m.points_mm.push_back(1000.0 * v);
  m.diameter_mm = 120;
  const PoseMetrics metrics(m);
  const VsdMetric vsd(mug);
  const std::vector<double> taus = {20.0};
  EXPECT_NEAR(vsd.Errors(truth, truth, cam, test_depth, 15, taus)[0], 0.0, 1e-9);
  const double hidden = vsd.Errors(turned(25), truth, cam, test_depth, 15, taus)[0];
  const double facing = vsd.Errors(turned(180), truth, cam, test_depth, 15, taus)[0];
  EXPECT_LT(hidden, 0.05);
  EXPECT_GT(facing, 4 * hidden) << "the handle in view, where the truth has the body";
  EXPECT_GT(metrics.Errors(turned(25), truth, cam).mspd_px, 10.0) << "the hidden handle's points move";
  // Shifted 40 mm across, most of the surface is elsewhere.
  Eigen::Isometry3d shifted = truth;
  shifted.translation().x() += 40;
  EXPECT_GT(vsd.Errors(shifted, truth, cam, test_depth, 15, taus)[0], 0.5);
}

TEST(Detections, BopCsvRoundTripAndLineNumberedErrors) {
  testing::TempDir dir;
  Detection d;
  d.scene_id = 1;
  d.im_id = 7;
  d.obj_id = 2;
  d.score = 0.75;
  d.R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  d.t_mm = {12.5, -3.25, 812.0};
  d.time_s = 0.031;
  WriteBopCsv(dir / "d.csv", {d, d});
  const auto back = ReadDetections(dir / "d.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].im_id, 7);
  EXPECT_EQ(back[1].line, 3);
  EXPECT_TRUE(back[0].R.isApprox(d.R, 1e-8));
  EXPECT_TRUE(back[0].t_mm.isApprox(d.t_mm, 1e-9));
  EXPECT_NEAR(back[0].time_s, 0.031, 1e-9);
  WriteFileAtomic(dir / "d.jsonl", "{\"scene_id\":1,\"im_id\":7,\"obj_id\":2,\"score\":0.5,\"R\":[1,0,0,0,1,0,0,0,1],\"t_m\":[0,0,0.8],\"scale\":1.1}\n");
  const auto j = ReadDetections(dir / "d.jsonl");
  ASSERT_EQ(j.size(), 1u);
  EXPECT_NEAR(j[0].t_mm.z(), 800.0, 1e-9);
  EXPECT_NEAR(*j[0].scale, 1.1, 1e-12);
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    WriteFileAtomic(dir / "bad.csv", text);
    try {
      ReadDetections(dir / "bad.csv");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kBadInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string header = "scene_id,im_id,obj_id,score,R,t,time\n";
  const std::string good = BopCsvLine(d) + "\n";
  expect_error(header + good + "1,7,2,0.5,1 0 0 0 1 0 0 0 1,0 0 800\n", "bad.csv:3: 6 fields");
  expect_error(header + good + "1,7,2,0.5,2 0 0 0 1 0 0 0 1,0 0 800,0.1\n", "bad.csv:3: R is not a rotation");
  expect_error(header + "1,7,2,high,1 0 0 0 1 0 0 0 1,0 0 800,0.1\n", "bad.csv:2: score");
  expect_error("hello\n", "bad.csv:1");
}

TEST(Eval, ScoresDetectionsAgainstRenderedGroundTruth) {
  testing::TempDir dir;
  Rng rng(3);
  WriteMesh(dir / "mug.ply", kitchen::Build("mug", rng, 3));
  RenderScenesOptions r;
  r.models = {(dir / "mug.ply").string()};
  r.out = dir / "bop";
  r.frames = 3;
  r.clutter = 1;
  RenderScenes(r, "test");
  // Perfect detections from the ground truth, one 40 mm off, and one false alarm.
  const auto gt = ReadJsonFile(dir / "bop/test/000001/scene_gt.json");
  std::vector<Detection> dets;
  for (const auto& [im, list] : gt.items()) {
    Detection d;
    d.scene_id = 1;
    d.im_id = std::stoi(im);
    d.obj_id = list[0]["obj_id"];
    d.score = 0.9;
    for (int i = 0; i < 9; ++i) d.R(i / 3, i % 3) = list[0]["cam_R_m2c"][std::size_t(i)];
    for (int i = 0; i < 3; ++i) d.t_mm[i] = list[0]["cam_t_m2c"][std::size_t(i)].get<double>();
    if (d.im_id == 2) d.t_mm.x() += 40;
    d.time_s = 0.02;
    dets.push_back(d);
  }
  Detection fa = dets[0];
  fa.score = 0.1;
  fa.t_mm.z() += 500;
  dets.push_back(fa);
  WriteBopCsv(dir / "dets.csv", dets);
  EvalOptions o;
  o.gt = dir / "bop";
  o.detections = dir / "dets.csv";
  o.json = dir / "report.json";
  const auto report = Evaluate(o);
  const auto& all = report["overall"];
  EXPECT_EQ(all["targets"].get<int>(), 3);
  EXPECT_NEAR(all["recall_addx_10"].get<double>(), 2.0 / 3.0, 1e-9) << "40 mm is over 10% of a mug's diameter";
  EXPECT_NEAR(all["precision_addx_10"].get<double>(), 2.0 / 4.0, 1e-9);
  EXPECT_NEAR(all["false_positives_per_frame"].get<double>(), 2.0 / 3.0, 1e-9);
  // 40 mm at these distances is well over 10 px: the same two of three at MSPD <= 10 px.
  EXPECT_NEAR(all["recall_mspd_10"].get<double>(), 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(all["false_positives_mspd_10_per_100_frames"].get<double>(), 200.0 / 3.0, 1e-9);
  EXPECT_NEAR(all["rotation_deg_median"].get<double>(), 0.0, 1e-6);
  // The translation error relative to the true distance: 0 but for the 40 mm one.
  EXPECT_NEAR(all["translation_rel_median"].get<double>(), 0.0, 1e-9);
  const double off_rel = 40.0 / dets[2].t_mm.norm();
  EXPECT_GT(all["translation_rel_p90"].get<double>(), 0.0);
  EXPECT_LE(all["translation_rel_p90"].get<double>(), 1.1 * off_rel);
  EXPECT_NEAR(all["time_per_frame_s"].get<double>(), 0.02, 1e-9);
  EXPECT_GT(all["ar_mssd"].get<double>(), 0.66);
  // VSD from the scenes' depth images: the same two of three (the 40 mm one shows its surface elsewhere).
  ASSERT_TRUE(all.contains("recall_vsd_03"));
  EXPECT_NEAR(all["recall_vsd_03"].get<double>(), 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(all["false_positives_vsd_03_per_100_frames"].get<double>(), 200.0 / 3.0, 1e-9) << "the 40 mm one and the false alarm";
  EXPECT_LT(all["ar_vsd"].get<double>(), 0.67);
  EXPECT_GT(all["ar_vsd"].get<double>(), 0.6);
  EXPECT_TRUE(fs::exists(dir / "report.json"));
  // Unknown objects and frames are named with their line.
  dets[1].obj_id = 9;
  WriteBopCsv(dir / "dets.csv", dets);
  try {
    Evaluate(o);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dets.csv:3: obj_id 9"), std::string::npos) << e.what();
  }
  dets[1].obj_id = 1;
  dets[1].im_id = 99;
  WriteBopCsv(dir / "dets.csv", dets);
  const auto cli = testing::RunCommand(testing::Protofind() + " eval --gt " + (dir / "bop").string() + " --detections " + (dir / "dets.csv").string());
  EXPECT_EQ(cli.exit_code, 3);
  EXPECT_NE(cli.output.find("dets.csv:3: scene 1 image 99"), std::string::npos) << cli.output;
}

}  // namespace
}  // namespace protofind
