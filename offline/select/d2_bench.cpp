// D2 shape distribution time for a 16k-triangle mesh at the default sample count (the bar is
// 100 ms). Uses the YCB mug from ../shared/data when present, a generated 16k-triangle mesh always.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "common/version.h"
#include "formats/mesh_io.h"
#include "offline/database/shapes.h"
#include "offline/select/d2.h"

namespace protofind {
namespace {

Mesh Generated16k() {
  // A wavy vase: 128 segments x 65 profile points, 16,384 triangles.
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i < 65; ++i) profile.emplace_back(0.05 + 0.01 * std::sin(i * 0.3), 0.15 * i / 64.0);
  Mesh m = shapes::Lathe(profile, 128);
  return m;
}

void BM_D2(benchmark::State& state, const Mesh& mesh) {
  D2Options o;
  for (auto _ : state) benchmark::DoNotOptimize(ComputeD2(mesh, o));
  state.counters["triangles"] = double(mesh.num_faces());
  state.counters["pairs"] = double(o.pairs);
}

}  // namespace
}  // namespace protofind

int main(int argc, char** argv) {
  using namespace protofind;
  static const Mesh generated = Generated16k();
  benchmark::RegisterBenchmark("D2/generated_vase", [](benchmark::State& s) { BM_D2(s, generated); })
      ->Unit(benchmark::kMillisecond);
  const std::filesystem::path ycb = std::filesystem::path(kSourceDir) / "../shared/data/models/ycb/models/025_mug/textured.obj";
  static Mesh mug;
  if (std::filesystem::exists(ycb)) {
    mug = LoadMesh(ycb).mesh;
    benchmark::RegisterBenchmark("D2/ycb_025_mug", [](benchmark::State& s) { BM_D2(s, mug); })->Unit(benchmark::kMillisecond);
  } else {
    std::fprintf(stderr, "note: %s absent; only the generated mesh is timed\n", ycb.c_str());
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
