#include "offline/database/make_database.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <map>
#include <sstream>

#include "common/files.h"
#include "common/hash.h"
#include "formats/mesh_io.h"
#include "offline/database/kitchen.h"
#include "offline/select/bench_selection.h"
#include "offline/sources/model_source.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

// One database for the whole suite: writing it takes well under a second.
class Database : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    MakeDatabaseOptions o;
    o.out = dir_->path() / "db";
    o.seed = 7;
    summary_ = MakeDatabase(o, "test");
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path db() { return dir_->path() / "db"; }
  static nlohmann::json Json(const std::string& name) { return nlohmann::json::parse(ReadFileBytes(db() / name)); }
  static testing::TempDir* dir_;
  static MakeDatabaseSummary summary_;
};
testing::TempDir* Database::dir_ = nullptr;
MakeDatabaseSummary Database::summary_;

TEST_F(Database, SameSeedSameBytes) {
  testing::TempDir other;
  MakeDatabaseOptions o;
  o.out = other.path();
  o.seed = 7;
  MakeDatabase(o, "test");
  const auto a = Json("catalog.json")["models"];
  const auto b = nlohmann::json::parse(ReadFileBytes(other.path() / "catalog.json"))["models"];
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i]["sha256"], b[i]["sha256"]) << a[i]["name"];
    EXPECT_EQ(Sha256File(other.path() / b[i]["file"].get<std::string>()), b[i]["sha256"]);
  }
}

TEST_F(Database, CoversClassesFormatsUnitsAndFaceCounts) {
  const auto truth = Json("truth.json")["models"];
  std::map<std::string, int> classes, roles, formats;
  std::map<double, int> units;
  std::map<std::string, int> axes;
  for (const auto& [uid, t] : truth.items()) {
    classes[t["class"]]++;
    roles[t["role"]]++;
    formats[t["format"]]++;
    units[t["metres_per_unit"]]++;
    axes[t["up_axis"]]++;
  }
  for (const auto& c : kitchen::ObjectClasses()) EXPECT_GE(classes[c], 22) << c;
  for (const std::string r : {"object", "other-meaning", "scene", "similar"}) EXPECT_GT(roles[r], 10) << r;
  for (const std::string f : {".obj", ".stl", ".ply", ".off", ".glb", ".dae", ".fbx"}) EXPECT_GT(formats[f], 3) << f;
  EXPECT_GT(units[1.0], 10);
  EXPECT_GT(units[0.01], 10);
  EXPECT_GT(units[0.001], 10);
  EXPECT_GT(axes["+y"], 10);
  EXPECT_GT(axes["+z"], 10);
  EXPECT_LE(summary_.min_faces, 40u);
  EXPECT_GE(summary_.max_faces, 5000u);
}

TEST_F(Database, QueriesReturnTheThreeKindsOfOutliersInRealisticShare) {
  const auto truth = Json("truth.json")["models"];
  const auto queries = Json("queries.json")["queries"];
  ASSERT_GE(queries.size(), 50u);
  auto source = MakeFolderSource(db(), LabelSet::Default());
  double outliers = 0, total = 0;
  std::map<std::string, int> kinds;
  for (const auto& q : queries) {
    const auto top = source->Search(q["query"], 12);
    EXPECT_GE(top.size(), 8u) << q["query"];
    for (const auto& r : top) {
      const auto& t = truth[r.uid];
      total++;
      if (t["class"] != q["label"]) {
        outliers++;
        kinds[t["role"]]++;
      }
    }
  }
  const double share = outliers / total;
  EXPECT_GE(share, 0.2);
  EXPECT_LE(share, 0.4);
  EXPECT_GT(kinds["other-meaning"], 0);
  EXPECT_GT(kinds["scene"], 0);
  EXPECT_GT(kinds["similar"], 0);
}

TEST_F(Database, EveryModelLoadsAsItsCatalogSays) {
  const auto truth = Json("truth.json")["models"];
  auto source = MakeFolderSource(db(), LabelSet::Default());
  int checked = 0;
  for (const auto& r : AllFolderRecords(*source)) {
    MeshLoadOptions o;
    const auto& t = truth[r.uid];
    // With the truth's unit and axis the model comes back at its real size (under 2 m).
    if (t["format"] != ".glb" && t["format"] != ".fbx" && t["format"] != ".dae") {
      o.units = std::to_string(t["metres_per_unit"].get<double>());
      o.up_axis = t["up_axis"];
    }
    const LoadedMesh m = LoadMesh(db() / r.file_name, o);
    EXPECT_EQ(m.mesh.num_faces(), t["faces"].get<std::size_t>()) << r.uid;
    EXPECT_LT(BoundingBox(m.mesh).size().maxCoeff(), 2.0) << r.uid << " " << t["shape"];
    EXPECT_GT(BoundingBox(m.mesh).size().maxCoeff(), 0.02) << r.uid << " " << t["shape"];
    ++checked;
  }
  EXPECT_EQ(checked, int(truth.size()));
}

// The bar, on a database other than the one the defaults were tuned on.
TEST_F(Database, SelectionBeatsTheBar) {
  BenchSelectionOptions o;
  o.database = db();
  o.queries = 50;
  std::ostringstream out;
  const auto report = BenchSelection(o, out, "test");
  EXPECT_EQ(report["queries"], 50);
  EXPECT_GE(report["precision"].get<double>(), 0.90) << out.str();
  EXPECT_GE(report["recall"].get<double>(), 0.80) << out.str();
  EXPECT_GT(report["precision"].get<double>(), report["raw_precision"].get<double>());
}

}  // namespace
}  // namespace protofind
