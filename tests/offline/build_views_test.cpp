#include "offline/views/build_views.h"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "common/random.h"
#include "formats/mesh_io.h"
#include "formats/view_pack.h"
#include "offline/database/kitchen.h"
#include "offline/database/shapes.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

// Two generated kitchen models (a mug and a pot, 12 cm and 20 cm) in a manifest, plus one in
// millimetres read as metres, which build-views must leave out.
fs::path WriteModels(const fs::path& dir) {
  EnsureDirectory(dir / "models");
  Rng rng(7);
  WriteMesh(dir / "models/mug.ply", kitchen::Build("mug", rng, 1));
  WriteMesh(dir / "models/pot.obj", kitchen::Build("cooking pot", rng, 1));
  MeshWriteOptions mm;
  mm.metres_per_unit = 0.001;
  WriteMesh(dir / "models/big.obj", kitchen::Build("mug", rng, 1), mm);
  const nlohmann::json manifest = {
      {"format", "protofind-models"},
      {"format_version", 1},
      {"label", "mug"},
      {"models",
       {{{"uid", "a"}, {"name", "mug a"}, {"file", "models/mug.ply"}, {"units", "m"}, {"up_axis", "+z"}, {"licence", "CC0"}},
        {{"uid", "b"}, {"name", "pot b"}, {"file", "models/pot.obj"}, {"units", "m"}, {"up_axis", "+z"}, {"licence", "CC0"}},
        {{"uid", "c"}, {"name", "mug in mm"}, {"file", "models/big.obj"}, {"units", "m"}, {"up_axis", "+z"}}}}};
  WriteFileAtomic(dir / "manifest.json", manifest.dump(1));
  return dir / "manifest.json";
}

const char* kRange = R"(longitude_min_deg: -40
longitude_max_deg: 40
latitude_min_deg: 20
latitude_max_deg: 45
roll_min_deg: -10
roll_max_deg: 10
distance_min_m: 0.6
distance_max_m: 0.75
camera: {fx: 500, fy: 500, cx: 319.5, cy: 239.5, width: 640, height: 480}
)";

struct Fixture {
  testing::TempDir dir;
  BuildViewsOptions options;
  Fixture() {
    options.models = WriteModels(dir / "in");
    WriteFileAtomic(dir / "range.yaml", kRange);
    options.pose_range = dir / "range.yaml";
    options.levels = 4;
    options.finest_level = 2;
    options.block_views = 64;
  }
};

TEST(BuildViews, PackIsTheSameForAnyThreadCountAndRun) {
  Fixture f;
  f.options.threads = 1;
  f.options.out = f.dir / "one.h5";
  const auto s = BuildViews(f.options, "test");
  EXPECT_EQ(s.models, 2u);
  EXPECT_EQ(s.left_out, 1u) << "the millimetre model is far too large for the pose range";
  EXPECT_GT(s.units, 4u);
  EXPECT_FALSE(fs::exists(f.options.PartsDir())) << "the parts folder goes once the pack is written";
  f.options.threads = 2;
  f.options.out = f.dir / "two.h5";
  BuildViews(f.options, "test");
  f.options.out = f.dir / "again.h5";
  BuildViews(f.options, "test");
  const std::string one = ReadFileBytes(f.dir / "one.h5");
  EXPECT_EQ(one, ReadFileBytes(f.dir / "two.h5"));
  EXPECT_EQ(one, ReadFileBytes(f.dir / "again.h5"));

  const ViewPack pack = ReadViewPack(f.dir / "one.h5");
  ASSERT_EQ(pack.models.size(), 2u);
  EXPECT_EQ(pack.models[0].name, "mug a");
  EXPECT_EQ(pack.models[0].label, "mug");
  ASSERT_EQ(pack.models[0].levels.size(), 2u);
  EXPECT_EQ(pack.models[0].levels[0].level, 2);
  EXPECT_EQ(pack.models[0].levels[1].level, 3);
  EXPECT_GT(pack.models[0].levels[0].views(), pack.models[0].levels[1].views());
  EXPECT_GT(pack.models[0].levels[0].features.size(), 100u);
  EXPECT_NE(pack.build_options_json.find("\"crease_deg\""), std::string::npos);
  EXPECT_NE(VerifyViewPack(f.dir / "one.h5").find("sound"), std::string::npos);
  EXPECT_NE(DescribeViewPack(f.dir / "one.h5").find("level 3:"), std::string::npos);
}

// A ten-sided cup (its sides meet at 36 degrees, the facets of a coarse round body): by default
// its crease angle rises above them and the views leave the facet edges out; --keep-facets keeps
// them. The pack records which.
TEST(BuildViews, FacetEdgesAreLeftOutUnlessKept) {
  Fixture f;
  EnsureDirectory(f.dir / "facets");
  WriteMesh(f.dir / "facets/cup.ply", shapes::Lathe({{0, 0}, {0.04, 0}, {0.04, 0.1}, {0, 0.1}}, 10));
  const nlohmann::json manifest = {{"format", "protofind-models"},
                                   {"format_version", 1},
                                   {"label", "cup"},
                                   {"models", {{{"uid", "c"}, {"name", "cup"}, {"file", "cup.ply"}, {"units", "m"}, {"up_axis", "+z"}}}}};
  WriteFileAtomic(f.dir / "facets/manifest.json", manifest.dump());
  f.options.models = f.dir / "facets/manifest.json";
  std::size_t features[2] = {0, 0};
  for (const bool skip : {true, false}) {
    f.options.edges.skip_facets = skip;
    f.options.out = f.dir / (skip ? "skip.h5" : "keep.h5");
    BuildViews(f.options, "test");
    const ViewPack pack = ReadViewPack(f.options.out);
    ASSERT_EQ(pack.models.size(), 1u);
    features[skip ? 0 : 1] = pack.models[0].levels[0].features.size();
    EXPECT_EQ(nlohmann::json::parse(pack.build_options_json).at("skip_facets").get<bool>(), skip) << pack.build_options_json;
  }
  EXPECT_LT(features[0], features[1]) << "the facet edges are left out by default";
  EXPECT_GT(features[0], features[1] / 3) << "the contours and rims stay";
}

TEST(BuildViews, ShardsMergeToTheBytesOfOneBuild) {
  Fixture f;
  f.options.out = f.dir / "single.h5";
  BuildViews(f.options, "test");
  f.options.out = f.dir / "merged.h5";
  f.options.sharded = true;
  std::size_t units = 0;
  for (int i : {2, 0}) {
    f.options.shard = {i, 3};
    units += BuildViews(f.options, "test").units;
  }
  EXPECT_FALSE(fs::exists(f.dir / "merged.h5")) << "a shard writes no pack";
  try {
    MergePacks(f.options.PartsDir(), f.dir / "merged.h5");
    ADD_FAILURE() << "merged with a shard missing";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    EXPECT_NE(std::string(e.what()).find("not finished"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(f.dir / "merged.h5"));
  f.options.shard = {1, 3};
  units += BuildViews(f.options, "test").units;
  const auto s = MergePacks(f.options.PartsDir(), f.dir / "merged.h5");
  EXPECT_EQ(s.units, units) << "the shards split the units without overlap";
  EXPECT_EQ(ReadFileBytes(f.dir / "single.h5"), ReadFileBytes(f.dir / "merged.h5"));

  // A parts folder of other options is refused, not mixed in.
  f.options.edges.crease_deg += 15;
  EXPECT_THROW(BuildViews(f.options, "test"), Error);
}

TEST(BuildViews, StoppedBuildResumesWithoutLosingWork) {
  Fixture f;
  f.options.out = f.dir / "reference.h5";
  f.options.block_views = 16;
  BuildViews(f.options, "test");
  f.options.out = f.dir / "resumed.h5";
  f.options.threads = 1;
  // Stop the build once a few units are finished, as SIGTERM would.
  std::atomic<bool> done{false};
  std::thread stopper([&] {
    while (!done) {
      std::error_code ec;
      std::size_t n = 0;
      for (auto it = fs::directory_iterator(f.options.PartsDir() / "units", ec); !ec && it != fs::directory_iterator(); ++it) n++;
      if (n >= 3) {
        BuildStopRequested().store(true);
        return;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  BuildViewsSummary first;
  bool stopped = false;
  try {
    first = BuildViews(f.options, "test");
  } catch (const Error& e) {
    stopped = e.code() == ExitCode::kInterrupted;
  }
  done = true;
  stopper.join();
  ASSERT_TRUE(stopped) << "the build ran to its end before it could be stopped";
  EXPECT_FALSE(fs::exists(f.dir / "resumed.h5"));
  std::size_t kept = 0;
  for (const auto& e : fs::directory_iterator(f.options.PartsDir() / "units")) kept += e.path().extension() == ".unit";
  ASSERT_GE(kept, 3u);
  // Damage one finished unit: it is rendered again, the others are not.
  const fs::path damaged = fs::directory_iterator(f.options.PartsDir() / "units")->path();
  std::string bytes = ReadFileBytes(damaged);
  bytes[bytes.size() / 2] ^= 0x5a;
  WriteFileAtomic(damaged, bytes);
  const auto second = BuildViews(f.options, "test");
  EXPECT_EQ(second.units_rendered, second.units - (kept - 1));
  EXPECT_EQ(ReadFileBytes(f.dir / "reference.h5"), ReadFileBytes(f.dir / "resumed.h5"));
}

TEST(BuildViews, CommandLineErrorsAndSigterm) {
  Fixture f;
  const std::string pf = testing::Protofind();
  const std::string in = (f.dir / "in").string(), range = f.options.pose_range.string(), out = (f.dir / "p.h5").string();
  auto run = [&](const std::string& args) { return testing::RunCommand(pf + " --log-level warn " + args); };
  auto r = run("build-views --models " + in + "/nothing.json --pose-range " + range + " --out " + out);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("nothing.json"), std::string::npos) << r.output;
  r = run("build-views --models " + in + " --pose-range " + range + " --out " + out + " --shard 3/2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = run("build-views --models " + in + " --pose-range " + in + "/manifest.json --out " + out);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  r = run("merge-packs --out " + out);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  r = run("pack-info " + in + "/manifest.json");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_FALSE(fs::exists(out));

  // SIGTERM (as Slurm sends at a time limit) on a build that would take long: exit code 7,
  // no pack, the finished units kept; the same command then finishes it. The signal goes as soon
  // as the first unit is on disk (a fixed delay raced the build as it got faster).
  const std::string big = "build-views --models " + in + " --pose-range " + range + " --out " + out +
                          " --finest-level 1 --pixel-step 1.5 --max-views-per-level 100000 --block-views 32 --threads ";
  r = testing::RunCommand("(" + pf + " --log-level warn " + big + "1 & p=$!; for i in $(seq 1 1000); do ls " + out +
                          ".parts/units/*.unit >/dev/null 2>&1 && break; sleep 0.01; done; kill -TERM $p; wait $p)");
  EXPECT_EQ(r.exit_code, 7) << r.output;
  EXPECT_NE(r.output.find("resume"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  std::size_t kept = 0;
  for (const auto& e : fs::directory_iterator(out + ".parts/units")) kept += e.path().extension() == ".unit";
  EXPECT_GT(kept, 0u);
  r = run(big + "2");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = run("verify " + out);
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(BuildViews, SlurmArrayScriptsBuildTheSamePack) {
  // The job-array task script run as four separate processes with the variables Slurm sets,
  // then the merge script; the pack equals a single-process build.
  Fixture f;
  const std::string pf = testing::Protofind();
  const std::string scripts = std::string(PROTOFIND_SOURCE_DIR) + "/scripts/slurm/";
  const std::string common = " --models " + (f.dir / "in").string() + " --pose-range " + f.options.pose_range.string() +
                             " --finest-level 2 --block-views 32";
  auto r = testing::RunCommand(pf + " --log-level warn build-views" + common + " --out " + (f.dir / "single.h5").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string out = (f.dir / "array.h5").string();
  for (int task = 0; task < 4; ++task) {
    r = testing::RunCommand("env PROTOFIND=" + pf + " SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                            " SLURM_ARRAY_TASK_COUNT=4 SLURM_CPUS_PER_TASK=1 bash " + scripts + "build_views_task.sh" + common + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("shard: " + std::to_string(task) + "/4"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(out));
  r = testing::RunCommand("env PROTOFIND=" + pf + " bash " + scripts + "merge_views.sh --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("sound"), std::string::npos) << r.output;
  EXPECT_EQ(ReadFileBytes(f.dir / "single.h5"), ReadFileBytes(out));
  // Outside an array the task script refuses to run.
  r = testing::RunCommand("env -u SLURM_ARRAY_TASK_ID PROTOFIND=" + pf + " bash " + scripts + "build_views_task.sh" + common + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("SLURM_ARRAY_TASK_ID"), std::string::npos) << r.output;
}

TEST(BuildViews, QueryGoesFromANameToAPackThatH5dumpReads) {
  testing::TempDir dir;
  const std::string pf = testing::Protofind() + " --log-level warn ";
  auto r = testing::RunCommand(pf + "make-database --out " + (dir / "db").string() + " --instances-per-class 4 --outliers-per-kind 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  WriteFileAtomic(dir / "range.yaml", kRange);
  const std::string pack = (dir / "mug.h5").string();
  r = testing::RunCommand(pf + "build-views --query mug --source " + (dir / "db").string() + " --count 6 --pose-range " +
                          (dir / "range.yaml").string() + " --out " + pack + " --finest-level 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("inliers:"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "mug.h5.work/morphed/manifest.json"));
  const ViewPack p = ReadViewPack(pack);
  ASSERT_GE(p.models.size(), 2u);
  for (const auto& m : p.models) EXPECT_EQ(m.label, "mug") << m.name;
  // Readable by HDF5's own tools (deps.sh installs hdf5-tools).
  r = testing::RunCommand("h5dump -p -H " + pack);
  ASSERT_EQ(r.exit_code, 0) << "h5dump missing or failing: " << r.output;
  EXPECT_NE(r.output.find("DATASET \"features\""), std::string::npos) << r.output.substr(0, 2000);
  EXPECT_NE(r.output.find("COMPRESSION DEFLATE"), std::string::npos);
  EXPECT_NE(r.output.find("CHECKSUM FLETCHER32"), std::string::npos);
  r = testing::RunCommand("h5dump -a /format " + pack);
  EXPECT_NE(r.output.find("protofind-viewpack"), std::string::npos) << r.output;
  r = testing::RunCommand(pf + "build-views --query mug --pose-range " + (dir / "range.yaml").string() + " --out " + pack + "2");
  EXPECT_EQ(r.exit_code, 2) << "--query needs --source: " << r.output;
}

}  // namespace
}  // namespace protofind
