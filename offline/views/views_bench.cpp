// bench_views: how fast edge views are built.
//  1. Views per second per core at 640x480, full resolution (level 0), for the YCB mug (16k
//     triangles, from ../shared/data when present) and a generated mug: one thread, then all.
//  2. The paper's Table IV (Klank et al. 2009): models of about 344, 1534, 1582 and 6660 faces,
//     half the view sphere, the distance range of three nearby places; the whole build-views
//     run (sampling, rendering, writing the pack) on all cores, beside the paper's minutes.
//
//   bench_views [--shared-data DIR] [--views N] [--threads N]
#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"
#include "common/random.h"
#include "common/threading.h"
#include "formats/mesh_io.h"
#include "formats/pose_range_io.h"
#include "offline/database/kitchen.h"
#include "offline/database/shapes.h"
#include "offline/views/build_views.h"
#include "offline/views/edge_views.h"
#include "offline/views/view_sampling.h"

namespace fs = std::filesystem;
using namespace protofind;

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

PoseRange TableRange() {
  PoseRange r;
  r.longitude_min_rad = -M_PI;
  r.longitude_max_rad = M_PI;
  r.latitude_min_rad = 10 * M_PI / 180;
  r.latitude_max_rad = 60 * M_PI / 180;
  r.distance_min_m = 0.5;
  r.distance_max_m = 1.0;
  r.camera = {525, 525, 319.5, 239.5, 640, 480};
  return r;
}

void ViewsPerSecond(const std::string& name, Mesh mesh, int views, int threads) {
  const Eigen::Vector3d centre = BoundingBox(mesh).center();
  double radius = 0;
  for (auto& v : mesh.vertices) {
    v -= centre;
    radius = std::max(radius, v.norm());
  }
  const PoseRange range = TableRange();
  const auto levels = SampleViews(range, radius, {1.0, 1, 0});
  const auto& all = levels[0].views;
  std::vector<ViewPose> pick;
  for (int i = 0; i < views; ++i) pick.push_back(all[std::size_t(i) * all.size() / std::size_t(views)]);
  const EdgeViewRenderer renderer(mesh);
  std::size_t features = 0;
  auto t = std::chrono::steady_clock::now();
  for (const auto& v : pick) features += renderer.Render(v.camera_from_object(), range.camera).size();
  const double one = Seconds(t);
  t = std::chrono::steady_clock::now();
  {
    const auto limit = LimitThreads(threads);
    tbb::parallel_for(std::size_t(0), pick.size(), [&](std::size_t i) { renderer.Render(pick[i].camera_from_object(), range.camera); });
  }
  const double many = Seconds(t);
  std::printf("%-28s %7zu faces  %5zu crease edges  %6.0f features/view  1 thread: %6.0f views/s/core (%.2f ms/view)  all threads: %6.0f views/s\n",
              name.c_str(), mesh.faces.size(), renderer.crease_edges(), double(features) / views, views / one, 1000 * one / views,
              views / many);
}

// A pot-like solid of revolution with 2 * segments * rings faces.
Mesh Pot(int segments, int rings) {
  std::vector<Eigen::Vector2d> profile = {{0.0, 0.0}};
  for (int i = 0; i < rings; ++i) {
    const double t = double(i) / std::max(1, rings - 1);
    profile.emplace_back(0.08 + 0.02 * std::sin(3.0 * t) + (i == rings - 1 ? 0.01 : 0.0), 0.15 * t);
  }
  profile.emplace_back(0.0, 0.15);
  return shapes::Lathe(profile, segments);
}

}  // namespace

int main(int argc, char** argv) {
  fs::path shared = fs::path(PROTOFIND_SOURCE_DIR) / "../shared/data";
  int views = 400, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--shared-data") shared = argv[i + 1];
    else if (a == "--views") views = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--threads") threads = std::max(0, std::atoi(argv[i + 1]));
    else {
      std::fprintf(stderr, "bench_views: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  try {
    std::printf("== views per second at 640x480, level 0 (bar: 500 views/s/core)\n");
    const fs::path mug = shared / "models/ycb/models/025_mug/textured.obj";
    if (fs::exists(mug)) {
      ViewsPerSecond("YCB 025_mug", LoadMesh(mug).mesh, views, threads);
    } else {
      std::printf("YCB mug: %s absent, skipped\n", mug.string().c_str());
    }
    Rng rng(3);
    ViewsPerSecond("generated mug", kitchen::Build("mug", rng, 2), views, threads);
    ViewsPerSecond("generated cooking pot", kitchen::Build("cooking pot", rng, 2), views, threads);

    std::printf("\n== Klank et al. 2009, Table IV: half the view sphere, three nearby places (bar: 5 s on 2 cores)\n");
    const fs::path dir = fs::temp_directory_path() / ("protofind-bench-views-" + std::to_string(::getpid()));
    EnsureDirectory(dir / "models");
    // Three places near each other (a table, a counter, a shelf) seen from a robot's head camera.
    WorldDescription world;
    world.camera = {525, 525, 319.5, 239.5, 640, 480};
    world.camera_position_m = {0, 0, 1.3};
    world.camera_look_at_m = {0.9, 0, 0.8};
    world.places = {{"table", {0.7, -0.3, 0.75}, {1.1, 0.3, 0.75}},
                    {"counter", {0.6, 0.35, 0.9}, {0.9, 0.6, 0.9}},
                    {"shelf", {0.9, -0.6, 1.0}, {1.1, -0.4, 1.0}}};
    world.object_height_m = 0.15;
    PoseRange range = DerivePoseRange(world, "bench world");
    range.latitude_min_rad = 0;  // half the view sphere, as in the paper's table
    range.latitude_max_rad = M_PI / 2;
    range.longitude_min_rad = -M_PI;
    range.longitude_max_rad = M_PI;
    WritePoseRange(dir / "range.json", range);
    std::printf("pose range: latitude 0-90 deg, longitude 360 deg, distance %.3f-%.3f m\n", range.distance_min_m, range.distance_max_m);
    struct Case {
      int faces, segments, rings;
      double paper_min;
    };
    for (const Case c : {Case{344, 43, 4, 2}, Case{1534, 59, 13, 17}, Case{1582, 113, 7, 26}, Case{6660, 111, 30, 95}}) {
      const std::string name = "pot_" + std::to_string(c.faces);
      const Mesh mesh = Pot(c.segments, c.rings);
      WriteMesh(dir / "models" / (name + ".ply"), mesh);
      const nlohmann::json manifest = {{"format", "protofind-models"},
                                       {"format_version", 1},
                                       {"label", "pot"},
                                       {"models", {{{"uid", name}, {"name", name}, {"file", "models/" + name + ".ply"}, {"units", "m"}, {"up_axis", "+z"}}}}};
      WriteFileAtomic(dir / (name + ".json"), JsonText(manifest));
      BuildViewsOptions o;
      o.models = dir / (name + ".json");
      o.pose_range = dir / "range.json";
      o.out = dir / (name + ".h5");
      o.threads = threads;
      const auto t = std::chrono::steady_clock::now();
      const auto summary = BuildViews(o, "bench_views");
      const double s = Seconds(t);
      std::printf("%5zu faces: %6zu views, %8zu features, %6.2f s   (paper: %3.0f min, %5.0fx faster)\n", mesh.faces.size(), summary.views,
                  summary.features, s, c.paper_min, c.paper_min * 60 / s);
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_views: %s\n", e.what());
    return 1;
  }
  return 0;
}
