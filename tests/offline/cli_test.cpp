// The protofind command line as a user meets it: exit codes, messages, and the stages chained.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdio>

#include "common/files.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;
using testing::Protofind;
using testing::RunCommand;

TEST(Cli, VersionHelpAndUsageErrors) {
  const auto v = RunCommand(Protofind() + " --version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_NE(v.output.find("protofind 0."), std::string::npos) << v.output;
  EXPECT_EQ(RunCommand(Protofind()).exit_code, 2) << "no subcommand";
  for (const std::string cmd : {"make-database", "fetch-models", "select-models", "bench-selection", "serve-models", "mesh-info"}) {
    const auto h = RunCommand(Protofind() + " " + cmd + " --help");
    EXPECT_EQ(h.exit_code, 0) << cmd;
    EXPECT_NE(h.output.find("--"), std::string::npos) << cmd;
  }
  const auto bad = RunCommand(Protofind() + " select-models --models x --out y --k 0");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--k"), std::string::npos) << bad.output;
  EXPECT_EQ(RunCommand(Protofind() + " fetch-models --query mug --out /tmp/x").exit_code, 2) << "--source is required";
  EXPECT_EQ(RunCommand(Protofind() + " --log-level chatty mesh-info /dev/null").exit_code, 2);
}

TEST(Cli, BadInputsNameTheFile) {
  testing::TempDir dir;
  const auto missing = RunCommand(Protofind() + " fetch-models --query mug --source " + (dir / "nowhere").string() +
                           " --out " + (dir / "o").string());
  EXPECT_EQ(missing.exit_code, 3) << missing.output;
  EXPECT_NE(missing.output.find("nowhere"), std::string::npos) << missing.output;

  WriteFileAtomic(dir / "broken.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n");
  const auto corrupt = RunCommand(Protofind() + " mesh-info " + (dir / "broken.stl").string());
  EXPECT_EQ(corrupt.exit_code, 3) << corrupt.output;
  EXPECT_NE(corrupt.output.find("broken.stl"), std::string::npos) << corrupt.output;

  WriteFileAtomic(dir / "manifest.json", "{\"format\": \"protofind-models\", \"models\": 3}");
  const auto damaged = RunCommand(Protofind() + " select-models --models " + (dir / "manifest.json").string() + " --out " +
                           (dir / "sel.json").string());
  EXPECT_EQ(damaged.exit_code, 3) << damaged.output;
  EXPECT_FALSE(fs::exists(dir / "sel.json"));
}

TEST(Cli, NameToSelectionEndToEnd) {
  testing::TempDir dir;
  const std::string pf = Protofind() + " --log-level warn ";
  ASSERT_EQ(RunCommand(pf + "make-database --out " + (dir / "db").string()).exit_code, 0);
  const auto fetch = RunCommand(pf + "fetch-models --query 'coffee mug' --source " + (dir / "db").string() + " --out " +
                         (dir / "mugs").string() + " --no-cache");
  ASSERT_EQ(fetch.exit_code, 0) << fetch.output;
  const auto select = RunCommand(pf + "select-models --models " + (dir / "mugs").string() + " --out " +
                          (dir / "sel.json").string() + " --picture " + (dir / "sheet.png").string());
  ASSERT_EQ(select.exit_code, 0) << select.output;
  const auto sel = nlohmann::json::parse(ReadFileBytes(dir / "sel.json"));
  EXPECT_EQ(sel["format"], "protofind-selection");
  EXPECT_EQ(sel["label"], "mug");
  EXPECT_EQ(sel["models"].size(), 12u);
  EXPECT_EQ(sel["distance_matrix"].size(), 12u);
  EXPECT_EQ(sel["manifest_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(sel["options"]["k"], 4);
  int inliers = 0;
  for (const auto& m : sel["models"]) inliers += m["inlier"].get<bool>();
  EXPECT_GE(inliers, 4);
  EXPECT_LT(inliers, 12);
  EXPECT_GT(fs::file_size(dir / "sheet.png"), 10000u);

  // A later run that fails keeps the earlier result.
  const std::string before = ReadFileBytes(dir / "sel.json");
  WriteFileAtomic(dir / "mugs" / "manifest.json", "not json");
  EXPECT_EQ(RunCommand(pf + "select-models --models " + (dir / "mugs").string() + " --out " + (dir / "sel.json").string()).exit_code, 3);
  EXPECT_EQ(ReadFileBytes(dir / "sel.json"), before);
}

}  // namespace
}  // namespace protofind


namespace protofind {
namespace {

TEST(Cli, ServeModelsThenFetchOverHttpThenStopOnSigterm) {
  testing::TempDir dir;
  const std::string pf = testing::Protofind() + " --log-level warn ";
  ASSERT_EQ(testing::RunCommand(pf + "make-database --instances-per-class 5 --outliers-per-kind 1 --out " + (dir / "db").string()).exit_code, 0);
  // The shell prints its pid, then becomes the server.
  FILE* server = popen(("sh -c 'echo $$; exec " + pf + "serve-models --port 0 --root " + (dir / "db").string() + "' 2>/dev/null").c_str(), "r");
  ASSERT_NE(server, nullptr);
  char line[256];
  ASSERT_NE(std::fgets(line, sizeof(line), server), nullptr);
  const pid_t pid = std::stoi(line);
  ASSERT_NE(std::fgets(line, sizeof(line), server), nullptr);
  std::string listening = line;
  ASSERT_EQ(listening.rfind("listening: ", 0), 0u) << listening;
  const std::string url = listening.substr(11, listening.find_last_not_of("\r\n") - 10);

  const auto fetch = testing::RunCommand(pf + "fetch-models --query bowl --source " + url + " --out " + (dir / "bowls").string() +
                                         " --cache-dir " + (dir / "cache").string());
  EXPECT_EQ(fetch.exit_code, 0) << fetch.output;
  const auto manifest = nlohmann::json::parse(ReadFileBytes(dir / "bowls" / "manifest.json"));
  EXPECT_EQ(manifest["source"], url);
  EXPECT_GE(manifest["models"].size(), 6u);

  ::kill(pid, SIGTERM);
  const int status = pclose(server);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "serve-models must stop cleanly on SIGTERM";

  // With the server gone, the client says so and names the address.
  const auto down = testing::RunCommand(pf + "fetch-models --query bowl --source " + url + " --out " + (dir / "x").string() + " --no-cache");
  EXPECT_EQ(down.exit_code, 5) << down.output;
  EXPECT_NE(down.output.find(url), std::string::npos) << down.output;
}


TEST(Cli, ConfigFileUsesTheFlagNames) {
  testing::TempDir dir;
  const std::string pf = testing::Protofind() + " --log-level warn ";
  ASSERT_EQ(testing::RunCommand(pf + "make-database --instances-per-class 6 --outliers-per-kind 1 --out " + (dir / "db").string()).exit_code, 0);
  ASSERT_EQ(testing::RunCommand(pf + "fetch-models --query mug --no-cache --source " + (dir / "db").string() + " --out " + (dir / "m").string()).exit_code, 0);
  WriteFileAtomic(dir / "select.toml", "[select-models]\nk = 3\ndistance = \"l1-pdf\"\nbins = 32\ngrow = 0\n");
  const auto r = testing::RunCommand(pf + "--config " + (dir / "select.toml").string() + " select-models --models " +
                                     (dir / "m").string() + " --out " + (dir / "s.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto options = nlohmann::json::parse(ReadFileBytes(dir / "s.json"))["options"];
  EXPECT_EQ(options["k"], 3);
  EXPECT_EQ(options["distance"], "l1-pdf");
  EXPECT_EQ(options["bins"], 32);
  EXPECT_EQ(options["grow"], 0.0);
  WriteFileAtomic(dir / "bad.toml", "[select-models]\nk = 0\n");
  EXPECT_EQ(testing::RunCommand(pf + "--config " + (dir / "bad.toml").string() + " select-models --models " +
                                (dir / "m").string() + " --out " + (dir / "s.json").string()).exit_code, 2);
}

TEST(Cli, MorphSelectedModelsAndRefuseBadInput) {
  testing::TempDir dir;
  const std::string pf = testing::Protofind() + " --log-level warn ";
  ASSERT_EQ(testing::RunCommand(pf + "make-database --instances-per-class 6 --outliers-per-kind 1 --out " + (dir / "db").string()).exit_code, 0);
  ASSERT_EQ(testing::RunCommand(pf + "fetch-models --query bowl --count 8 --no-cache --source " + (dir / "db").string() + " --out " + (dir / "f").string()).exit_code, 0);
  ASSERT_EQ(testing::RunCommand(pf + "select-models --models " + (dir / "f").string() + " --out " + (dir / "sel.json").string()).exit_code, 0);
  const auto sel = nlohmann::json::parse(ReadFileBytes(dir / "sel.json"));
  std::vector<int> inliers;
  for (const auto& m : sel["models"]) {
    if (m["inlier"].get<bool>()) inliers.push_back(m["rank"].get<int>());
  }
  ASSERT_GE(inliers.size(), 2u);
  const std::string pair = std::to_string(inliers[0]) + "-" + std::to_string(inliers[1]);
  const auto morph = testing::RunCommand(pf + "morph-models --selection " + (dir / "sel.json").string() + " --out " + (dir / "m").string() +
                                         " --pairs " + pair + " --eps 0.25 --eps 0.5 --picture " + (dir / "m.png").string());
  ASSERT_EQ(morph.exit_code, 0) << morph.output;
  const auto manifest = nlohmann::json::parse(ReadFileBytes(dir / "m" / "manifest.json"));
  EXPECT_EQ(manifest["format"], "protofind-models");
  EXPECT_EQ(manifest["selection_sha256"].get<std::string>().size(), 64u);
  int morphs = 0;
  for (const auto& m : manifest["models"]) {
    if (m["role"] != "morph") continue;
    ++morphs;
    EXPECT_TRUE(fs::exists(dir / "m" / m["file"].get<std::string>())) << m["file"];
    const double overlap = m["morph"]["alignment"]["overlap"].get<double>();
    EXPECT_GT(overlap, 0.0);
    EXPECT_LE(overlap, 1.0);
    EXPECT_GT(m["morph"]["alignment"]["mean_distance_m"].get<double>(), 0.0);
    EXPECT_EQ(m["morph"]["collapsed_faces"], 0);
  }
  EXPECT_EQ(morphs, 2);
  EXPECT_GT(fs::file_size(dir / "m.png"), 5000u);
  // The morph manifest feeds the next stage like a fetched one: select-models reads it.
  EXPECT_EQ(testing::RunCommand(pf + "select-models --models " + (dir / "m").string() + " --out " + (dir / "s2.json").string()).exit_code, 0);

  const std::string base = pf + "morph-models --selection " + (dir / "sel.json").string() + " --out " + (dir / "bad").string();
  EXPECT_EQ(testing::RunCommand(base + " --eps 1.5").exit_code, 2);
  EXPECT_EQ(testing::RunCommand(base + " --pairs 1-1").exit_code, 2);
  EXPECT_EQ(testing::RunCommand(base + " --pairs banana").exit_code, 2);
  // A selection naming a model file that is gone.
  auto broken = sel;
  for (auto& m : broken["models"]) {
    if (m["inlier"].get<bool>()) {
      m["file"] = (dir / "gone.obj").string();
      break;
    }
  }
  WriteFileAtomic(dir / "broken.json", broken.dump());
  const auto missing = testing::RunCommand(pf + "morph-models --selection " + (dir / "broken.json").string() + " --out " + (dir / "bad").string());
  EXPECT_EQ(missing.exit_code, 3) << missing.output;
  EXPECT_NE(missing.output.find("gone.obj"), std::string::npos) << missing.output;
  EXPECT_FALSE(fs::exists(dir / "bad" / "manifest.json"));
}

}  // namespace
}  // namespace protofind
