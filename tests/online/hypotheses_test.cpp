// Multi-model belief: detections of a query's models that agree on one object become one
// hypothesis; a model that agrees with none of the chosen ones is marked unsupported.
#include <gtest/gtest.h>

#include "online/belief/hypotheses.h"

namespace protofind {
namespace {

ObjectDetection Det(int model, double score, cv::Rect2d box, Eigen::Vector3d t, bool metric, std::string label = "mug") {
  ObjectDetection d;
  d.model = model;
  d.label = std::move(label);
  d.score = score;
  d.box = box;
  d.t_m = t;
  d.metric = metric;
  return d;
}

const std::map<int, std::string> kModels = {{0, "mug"}, {1, "mug"}, {2, "mug"}, {3, "pot"}};

TEST(Hypotheses, ModelsThatAgreeFormOneHypothesisAndTheOutlierIsUnsupported) {
  // Models 0 and 1 on the same mug at 1 m (stereo), model 2 elsewhere, model 3 of another query.
  const std::vector<ObjectDetection> dets = {
      Det(0, 0.9, {300, 200, 50, 60}, {0.0, 0.0, 1.0}, true),
      Det(1, 0.8, {302, 198, 52, 62}, {0.004, -0.002, 1.01}, true),
      Det(2, 0.85, {100, 100, 40, 40}, {-0.4, -0.3, 1.2}, true),
      Det(3, 0.7, {300, 200, 50, 60}, {0.0, 0.0, 1.0}, true, "pot"),
  };
  const BeliefResult r = GroupHypotheses(dets, kModels, 525);
  ASSERT_EQ(r.hypotheses.size(), 3u);
  const Hypothesis& best = r.hypotheses[std::size_t(r.chosen.at("mug"))];
  EXPECT_EQ(best.label, "mug");
  EXPECT_EQ(best.detections, (std::vector<int>{0, 1}));
  EXPECT_NEAR(best.belief, (0.9 + 0.8) / 3, 1e-12);  // of the query's three models
  EXPECT_EQ(r.chosen.at("pot"), 0);  // one of one model: the higher belief
  EXPECT_TRUE(r.model_supports.at(0));
  EXPECT_TRUE(r.model_supports.at(1));
  EXPECT_FALSE(r.model_supports.at(2));
  EXPECT_TRUE(r.model_supports.at(3));  // the pot query's own chosen hypothesis
  EXPECT_EQ(r.hypotheses[0].detections, (std::vector<int>{3}));
}

TEST(Hypotheses, AModelScoringFarUnderTheBestOneThereDoesNotSupportIt) {
  // Three models at one place; the third explains it far worse (another shape fitting a part).
  std::vector<ObjectDetection> dets = {Det(0, 0.95, {300, 200, 50, 60}, {0, 0, 1.0}, true), Det(1, 0.9, {301, 200, 50, 60}, {0, 0, 1.0}, true),
                                       Det(2, 0.6, {300, 201, 50, 60}, {0, 0, 1.0}, true)};
  BeliefResult r = GroupHypotheses(dets, kModels, 525);
  const Hypothesis& best = r.hypotheses[std::size_t(r.chosen.at("mug"))];
  EXPECT_EQ(best.detections, (std::vector<int>{0, 1}));
  EXPECT_FALSE(r.model_supports.at(2));
  // At min_relative_score of the best's score it joins.
  dets[2].score = BeliefOptions{}.min_relative_score * 0.95 + 1e-9;
  r = GroupHypotheses(dets, kModels, 525);
  EXPECT_EQ(r.hypotheses[std::size_t(r.chosen.at("mug"))].detections, (std::vector<int>{0, 1, 2}));
  EXPECT_TRUE(r.model_supports.at(2));
}

TEST(Hypotheses, PositionsMustAgreeIn3DNotOnlyInTheImage) {
  // Same image box, but 25 cm apart in depth (stereo): two objects one behind the other.
  std::vector<ObjectDetection> dets = {Det(0, 0.9, {300, 200, 50, 60}, {0, 0, 1.0}, true), Det(1, 0.8, {300, 200, 50, 60}, {0, 0, 1.25}, true)};
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 2u);
  // 6% apart in depth: what two models' stereo scales differ by; one object. But as far apart
  // across the line of sight (half the object's size): two.
  dets[1].t_m = {0, 0, 1.06};
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 1u);
  dets[1].t_m = {0.06, 0, 1.0};
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 2u);
  dets[1].t_m = {0, 0, 1.25};
  // Monocular: a 25% farther match is what a 25% larger model gives: it agrees; 60% does not.
  dets[0].metric = dets[1].metric = false;
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 1u);
  dets[1].t_m.z() = 1.6;
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 2u);
  // Boxes apart: never one object.
  dets[1].t_m.z() = 1.0;
  dets[1].box.x = 400;
  EXPECT_EQ(GroupHypotheses(dets, kModels, 525).hypotheses.size(), 2u);
}

TEST(Hypotheses, OneDetectionPerModelAndModelsWithoutDetectionsAreUnsupported) {
  // Two detections of model 0 on one place: the weaker one cannot join the first's hypothesis.
  const std::vector<ObjectDetection> dets = {Det(0, 0.9, {300, 200, 50, 60}, {0, 0, 1.0}, true), Det(0, 0.7, {301, 200, 50, 60}, {0, 0, 1.0}, true)};
  const BeliefResult r = GroupHypotheses(dets, kModels, 525);
  ASSERT_EQ(r.hypotheses.size(), 2u);
  EXPECT_EQ(r.hypotheses[0].detections, (std::vector<int>{0}));
  EXPECT_FALSE(r.model_supports.at(1));
  EXPECT_FALSE(r.model_supports.at(2));
  EXPECT_TRUE(GroupHypotheses({}, kModels, 525).hypotheses.empty());
}

}  // namespace
}  // namespace protofind
