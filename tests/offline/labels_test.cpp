#include "offline/sources/labels.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/files.h"
#include "offline/sources/model_source.h"
#include "test_util.h"

namespace protofind {
namespace {

TEST(Labels, TokenizeFoldsCaseAndPunctuation) {
  EXPECT_EQ(Tokenize("Coffee-Mug_2 (large)"), (std::vector<std::string>{"coffee", "mug", "2", "large"}));
  EXPECT_TRUE(Tokenize("  --  ").empty());
}

TEST(Labels, ResolveSynonymsAndQualifiers) {
  const LabelSet labels = LabelSet::Default();
  EXPECT_EQ(labels.Resolve("mug"), "mug");
  EXPECT_EQ(labels.Resolve("large coffee mug"), "mug");
  EXPECT_EQ(labels.Resolve("Saucepan"), "cooking pot");
  EXPECT_EQ(labels.Resolve("cast iron skillet"), "frying pan");
  EXPECT_EQ(labels.Resolve("giraffe"), "");
  EXPECT_EQ(labels.Resolve("YCB cups"), "cup");
  EXPECT_EQ(labels.Qualifiers("large white coffee mug"), (std::vector<std::string>{"large", "white"}));
}

TEST(Labels, HierarchyReachesChildren) {
  const LabelSet labels = LabelSet::Default();
  EXPECT_EQ(labels.Ancestors("cooking pot"), (std::vector<std::string>{"cooking pot", "pot", "container"}));
  const auto phrases = labels.SearchPhrases("pot");
  auto has = [&](const std::string& p) { return std::find(phrases.begin(), phrases.end(), p) != phrases.end(); };
  EXPECT_TRUE(has("pot"));
  EXPECT_TRUE(has("cooking pot"));
  EXPECT_TRUE(has("saucepan"));
  EXPECT_TRUE(has("teapot"));
  EXPECT_FALSE(has("mug"));
  EXPECT_EQ(labels.SearchPhrases("giraffe toy"), (std::vector<std::string>{"giraffe toy"}));
}

TEST(Labels, UserFileExtendsTheShippedOne) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "mine.json", R"({"format": "protofind-labels", "format_version": 1,
    "labels": {"mug": {"synonyms": ["stein"]}, "wok": {"synonyms": ["karahi"], "parent": "pan"}, "pan": {}}})");
  LabelSet labels = LabelSet::Default();
  labels.Merge(LabelSet::FromFile(dir / "mine.json"));
  EXPECT_EQ(labels.Resolve("beer stein"), "mug");
  EXPECT_EQ(labels.Resolve("karahi"), "wok");
  EXPECT_EQ(labels.Resolve("coffee mug"), "mug") << "shipped synonyms stay";
}

TEST(Labels, BadFilesNameTheProblem) {
  testing::TempDir dir;
  auto expect = [&](const std::string& text, const std::string& needle) {
    WriteFileAtomic(dir / "l.json", text);
    try {
      LabelSet::FromFile(dir / "l.json");
      FAIL() << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kBadInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect("{not json", "not valid JSON");
  expect(R"({"format": "other"})", "not a protofind-labels file");
  expect(R"({"format": "protofind-labels", "labels": {"a": {"parent": "b"}}})", "'b'");
  expect(R"({"format": "protofind-labels", "labels": {"a": {"parent": "b"}, "b": {"parent": "a"}}})", "ancestor");
  expect(R"({"format": "protofind-labels", "labels": {"a": {"synonyms": "x"}}})", "synonyms");
}

TEST(Ranking, NameBeatsTagsQualifiersCountPopularityBreaksTies) {
  const LabelSet labels = LabelSet::Default();
  auto rec = [](const std::string& uid, const std::string& name, std::vector<std::string> tags) {
    ModelRecord m;
    m.uid = uid;
    m.name = name;
    m.tags = std::move(tags);
    m.file_name = uid + ".obj";
    return m;
  };
  std::vector<ModelRecord> r = {rec("a", "Coffee mug", {}), rec("b", "Thing", {"mug"}), rec("c", "Thing", {"mug", "white"}),
                                rec("d", "Giraffe", {"toy"}), rec("e", "Thing", {"mug"})};
  r[4].popularity = 10;
  const auto ranked = RankRecords(r, labels, "white mug", 10);
  ASSERT_EQ(ranked.size(), 4u) << "the giraffe does not match";
  EXPECT_EQ(ranked[0].uid, "a");  // name match (3) + no qualifier = 3; c: tags (2) + white (0.5)
  EXPECT_EQ(ranked[1].uid, "c");
  EXPECT_EQ(ranked[2].uid, "e");  // more popular than b
  EXPECT_EQ(ranked[3].uid, "b");
  EXPECT_EQ(RankRecords(r, labels, "white mug", 2).size(), 2u);
}


TEST(Labels, PluralsMatchTheirSingular) {
  EXPECT_EQ(Singular("cups"), "cup");
  EXPECT_EQ(Singular("glasses"), "glass");
  EXPECT_EQ(Singular("glass"), "glass");
  EXPECT_EQ(Singular("dishes"), "dish");
  EXPECT_EQ(Singular("knives"), "knive");  // irregular plurals are not handled
  EXPECT_EQ(Singular("bus"), "bus");
  ModelRecord r;
  r.uid = "ycb-065-a";
  r.name = "065-a_cups";
  r.tags = {"cups"};
  EXPECT_GT(RelevanceScore(r, {"cup"}, {}), 0.0);
}

}  // namespace
}  // namespace protofind
