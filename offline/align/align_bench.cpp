// Alignment and morphing figures:
//  1. recovery of known transforms over 200 trials (generated models, and real meshes from
//     ../shared/data when present): success rate (bar: 95%), rotation error on non-symmetric models;
//  2. time of 10,000 against 10,000 points, all 24 starts (bar: 0.5 s on 2 cores), on 1 and 2
//     threads, beside Open3D's point-to-point ICP from the same starts on the same points when
//     Open3D is installed (bar: ours 2x faster at equal or better error);
//  3. morph quality at eps = 0.5 over in-class pairs: Chamfer distance of the morph to source and
//     destination as a share of source-to-destination (bar: each in [35%, 65%]), collapsed faces;
//  4. morphs with known correspondences: a model against a copy of itself scaled about its centre,
//     where the exact midway morph is known: how far ours is from it, and the Chamfer shares of
//     both (the exact morph's own shares show what the band of section 3 asks of thin walls).
//   bench_align [TRIALS] [morph]   ("morph": section 3 only; PROTOFIND_BENCH_VERBOSE=1 prints every pair)
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "common/random.h"
#include "common/sampling.h"
#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/align/alignment.h"
#include "offline/align/cube_rotations.h"
#include "offline/align/kdtree.h"
#include "offline/align/morph.h"
#include "offline/align/recovery.h"
#include "offline/database/kitchen.h"

#ifdef PROTOFIND_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#endif

namespace fs = std::filesystem;
using namespace protofind;

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct Named {
  std::string name;
  Mesh mesh;
  bool symmetric;  // judged by distance only
};

// Mean closest-point distance both ways between moved source and target points.
double SymmetricError(const std::vector<Eigen::Vector3d>& moved, const std::vector<Eigen::Vector3d>& target) {
  const KdTree tm(moved), tt(target);
  double a = 0, b = 0;
  for (const auto& p : moved) a += std::sqrt(tt.Nearest(p).squared_distance);
  for (const auto& p : target) b += std::sqrt(tm.Nearest(p).squared_distance);
  return 0.5 * (a / double(moved.size()) + b / double(target.size()));
}

void Recovery(const std::vector<Named>& models, int trials) {
  std::printf("\n== 1. recovery of known transforms: %d trials (cube rotation + up to 25 deg, shift 20%%, scale 0.5-2, 1%% noise)\n", trials);
  std::printf("  %-22s %8s %10s %12s %10s\n", "model", "success", "mean err", "rot err med", "time/trial");
  int ok_all = 0, n_all = 0;
  for (const auto& m : models) {
    const int n = std::max(1, trials / int(models.size()));
    int ok = 0;
    double err = 0, t = 0;
    std::vector<double> rot;
    for (int i = 0; i < n; ++i) {
      const RecoveryTrial r = RunRecoveryTrial(m.mesh, 7000 + std::uint64_t(i) * 13);
      ok += r.success;
      err += r.error_ratio;
      t += r.seconds;
      rot.push_back(r.rotation_error_deg);
    }
    std::sort(rot.begin(), rot.end());
    char rot_text[32];
    if (m.symmetric) std::snprintf(rot_text, sizeof(rot_text), "(symmetric)");
    else std::snprintf(rot_text, sizeof(rot_text), "%.2f deg", rot[rot.size() / 2]);
    std::printf("  %-22s %4d/%-3d %9.3f%% %12s %9.3f s\n", m.name.c_str(), ok, n, 100 * err / n, rot_text, t / n);
    ok_all += ok;
    n_all += n;
  }
  std::printf("  overall: %d/%d = %.1f%% (bar 95%%)\n", ok_all, n_all, 100.0 * ok_all / n_all);
}

void Speed(const Mesh& mesh) {
  std::printf("\n== 2. 10,000 against 10,000 points, all 24 starts\n");
  const SurfaceSampler s(mesh);
  const auto source = s.Sample(10000, 1);
  const auto base = s.Sample(10000, 2);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * CubeRotations()[17];
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : base) target.push_back(1.4 * (r * p) + Eigen::Vector3d(0.02, -0.01, 0.03));
  AlignmentResult ours;
  for (int threads : {1, 2}) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    double best = 1e9;
    for (int rep = 0; rep < 3; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      ours = AlignPointSets(source, target);
      best = std::min(best, Seconds(t0));
    }
    std::vector<Eigen::Vector3d> moved;
    for (const auto& p : source) moved.push_back(ours.Apply(p));
    std::printf("  protofind, %d thread%s: %.3f s (bar 0.5 s on 2), error %.4f mm both ways\n", threads, threads > 1 ? "s" : " ",
                best, 1000 * SymmetricError(moved, target));
  }
#ifdef PROTOFIND_HAVE_OPEN3D
  using namespace open3d;
  geometry::PointCloud src, dst;
  src.points_ = source;
  dst.points_ = target;
  // The same starts as ours: D2 scale, centroids, the 24 cube rotations.
  const Eigen::Vector3d cs = src.GetCenter(), ct = dst.GetCenter();
  const double s0 = ours.initial_scale;
  const double max_dist = (dst.GetMaxBound() - dst.GetMinBound()).norm();
  const auto t0 = std::chrono::steady_clock::now();
  pipelines::registration::RegistrationResult best;
  best.inlier_rmse_ = 1e18;
  for (const auto& r0 : CubeRotations()) {
    Eigen::Matrix4d init = Eigen::Matrix4d::Identity();
    init.block<3, 3>(0, 0) = s0 * r0;
    init.block<3, 1>(0, 3) = ct - s0 * (r0 * cs);
    const auto res = pipelines::registration::RegistrationICP(
        src, dst, max_dist, init, pipelines::registration::TransformationEstimationPointToPoint(true),
        pipelines::registration::ICPConvergenceCriteria(1e-6, 1e-6, 30));
    if (res.inlier_rmse_ < best.inlier_rmse_) best = res;
  }
  const double t_o3d = Seconds(t0);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& p : source) moved.push_back(best.transformation_.block<3, 3>(0, 0) * p + best.transformation_.block<3, 1>(0, 3));
  std::printf("  Open3D %s point-to-point ICP (with scaling), same 24 starts: %.3f s, error %.4f mm both ways\n",
              "0.16", t_o3d, 1000 * SymmetricError(moved, target));
#else
  std::printf("  Open3D not found at build time (apt-get install libopen3d-dev, then rebuild) - no comparison\n");
#endif
}

void MorphQuality(const std::vector<std::pair<std::string, std::vector<Mesh>>>& classes) {
  std::printf("\n== 3. morph quality at eps 0.5, in-class pairs (Chamfer to source / to destination as a share of source-destination)\n");
  int in_band = 0, total = 0;
  std::size_t collapsed = 0;
  for (const auto& [name, meshes] : classes) {
    double lo = 1, hi = 0;
    for (std::size_t i = 0; i + 1 < meshes.size(); ++i) {
      const Mesh& a = meshes[i];
      const Mesh& b = meshes[i + 1];
      const AlignmentResult al = AlignMeshes(a, b);
      Mesh aligned = a;
      TransformMesh(al.target_from_source(), &aligned);
      const auto m = MorphMeshes(a, b, al);
      collapsed += m[0].collapsed_faces;
      const double between = ChamferDistance(aligned, b, 50000);
      const double rs = ChamferDistance(m[0].mesh, aligned, 50000) / between, rd = ChamferDistance(m[0].mesh, b, 50000) / between;
      lo = std::min({lo, rs, rd});
      hi = std::max({hi, rs, rd});
      in_band += rs >= 0.35 && rs <= 0.65 && rd >= 0.35 && rd <= 0.65;
      if (std::getenv("PROTOFIND_BENCH_VERBOSE")) std::printf("    %s %zu-%zu: %.0f%% / %.0f%%\n", name.c_str(), i, i + 1, 100 * rs, 100 * rd);
      ++total;
    }
    std::printf("  %-12s %zu pairs: shares %.0f%% .. %.0f%%\n", name.c_str(), meshes.size() - 1, 100 * lo, 100 * hi);
  }
  std::printf("  pairs with both shares in [35%%, 65%%]: %d/%d; collapsed faces: %zu\n", in_band, total, collapsed);
}

void KnownCorrespondences(const std::vector<std::pair<std::string, std::vector<Mesh>>>& classes) {
  std::printf("\n== 4. known correspondences: a model against its copy scaled by k about its centre (exact midway: scaled by (1 + k) / 2)\n");
  std::printf("  %-12s %5s %12s %20s %20s %14s\n", "class", "k", "Chamfer", "exact morph shares", "our morph shares", "ours to exact");
  for (const auto& [name, meshes] : classes) {
    for (double k : {1.03, 1.06, 1.1, 1.2}) {
      const Mesh& destination = meshes[0];
      const Eigen::Vector3d centre = BoundingBox(destination).center();
      Mesh source = destination, exact = destination;
      for (auto& v : source.vertices) v = centre + k * (v - centre);
      for (auto& v : exact.vertices) v = centre + 0.5 * (1 + k) * (v - centre);
      const Mesh ours = MorphMeshes(source, destination, AlignmentResult{})[0].mesh;  // identity: already in place
      const double between = ChamferDistance(source, destination, 50000);
      std::printf("  %-12s %5.2f %9.2f mm %9.0f%% / %3.0f%% %9.0f%% / %3.0f%% %11.3f mm\n", name.c_str(), k, 1000 * between,
                  100 * ChamferDistance(exact, source, 50000) / between, 100 * ChamferDistance(exact, destination, 50000) / between,
                  100 * ChamferDistance(ours, source, 50000) / between, 100 * ChamferDistance(ours, destination, 50000) / between,
                  1000 * ChamferDistance(ours, exact, 50000));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 200;
  std::vector<Named> models;
  auto gen = [](const std::string& kind, std::uint64_t seed, int detail) {
    Rng r(seed);
    return kitchen::Build(kind, r, detail);
  };
  models.push_back({"generated mug", gen("mug", 3, 5), false});
  models.push_back({"generated teapot", gen("teapot", 3, 5), false});
  models.push_back({"generated pitcher", gen("pitcher", 3, 5), false});
  models.push_back({"generated frying pan", gen("frying pan", 3, 5), true});
  models.push_back({"generated bottle", gen("bottle", 3, 5), true});
  const fs::path data = fs::path(kSourceDir) / "../shared/data/models";
  const std::vector<std::tuple<std::string, std::string, bool>> real = {
      {"YCB 025 mug", "ycb/models/025_mug/textured.obj", false},
      {"YCB 019 pitcher", "ycb/models/019_pitcher_base/textured.obj", false},
      {"YCB 035 power drill", "ycb/models/035_power_drill/textured.obj", false},
      {"Utah teapot", "classic/utah-teapot/teapot.obj", false},
      {"YCB 024 bowl", "ycb/models/024_bowl/textured.obj", true}};
  for (const auto& [name, file, symmetric] : real) {
    if (fs::exists(data / file)) models.push_back({name, LoadMesh(data / file).mesh, symmetric});
  }
  if (models.size() == 5) std::printf("note: %s absent; generated models only\n", data.c_str());
  const bool morph_only = argc > 2 && std::string(argv[2]) == "morph";
  if (!morph_only) {
    Recovery(models, trials);
    Speed(models.size() > 5 ? models[5].mesh : models[0].mesh);
  }
  std::vector<std::pair<std::string, std::vector<Mesh>>> classes;
  for (const std::string kind : {"mug", "cup", "bowl", "cooking pot", "bottle", "teapot"}) {
    std::vector<Mesh> v;
    for (std::uint64_t s = 1; s <= 4; ++s) v.push_back(gen(kind, 100 + s, 4 + int(s % 3)));
    classes.emplace_back(kind, v);
  }
  MorphQuality(classes);
  KnownCorrespondences(classes);
  return 0;
}
