#pragma once
// From a search match to a refined 6-DoF pose, as match-online and bench_match run it: the
// matched view's 3D edge points are pulled onto the full-resolution image edges (RefinePose,
// RefineMatch); then, for the detections kept, when the refined pose looks at the object from
// nearer another view of the pack, that view's edge points (the contours seen from there) are
// refined once more from it (RefineFromNearestViews).
#include <cmath>
#include <functional>
#include <vector>

#include "online/refine/free_space.h"
#include "online/refine/pose_refinement.h"
#include "online/search/shape_search.h"

namespace protofind {

// A view's 3D edge points with their normals' image directions rotated in-plane by `roll_rad`.
std::vector<EdgePoint> ViewEdgePoints(const SearchModels::View& view, double roll_rad);
// Those of an even subset of at most `count` of `features` (EvenSubset's), without making the rest.
std::vector<EdgePoint> ViewEdgePoints(const std::vector<SearchModels::Feature>& features, double roll_rad, std::size_t count);

// The matched view's edge points at the match.
std::vector<EdgePoint> MatchEdgePoints(const SearchModels& models, const Match& m);

// The finest stored view of `model` whose camera position, seen from the object, is nearest to
// the one of `camera_from_object` (angle, and log distance ratio weighted a fifth), and the in-plane
// rotation of that view in the pose.
int NearestView(const SearchModels& models, int model, const Eigen::Isometry3d& camera_from_object, double* roll_rad);

struct RefinedMatch {
  RefinedPose pose;
  int view = 0;                   // the view whose edge points gave the final pose
  std::vector<EdgePoint> points;  // those points, their normals as in the image at the pose
  bool on_subset = false;         // `pose` was refined on an even subset of `points` only
};

// `level` is the full-resolution gradient image of camera `k`. With `max_points`, the pose is
// refined on an even subset of at most that many of the view's points (the cheaper refinement
// that ranks the search's matches; RefineKeptMatch refines the kept ones on all of them).
RefinedMatch RefineMatch(const SearchModels& models, const Match& m, const GradientLevel& level, const CameraIntrinsics& k,
                         const RefineOptions& options = {}, std::size_t max_points = 0);

// The search's matches refined for ranking (RefineMatch on at most kRankingPoints points), in
// their order. In two stages: every match is refined for kRankingFirstIterations iterations
// (until the search range along the normals is down to 2 px); then only those that no overlapping
// match of the same model (box IoU above `max_overlap`: the ones the ranking's overlap test will
// compare) outscores by more than kRankingLead go on, exactly as one refinement would. The others
// keep their first stage's pose and score; the detections kept are refined again on all points
// (RefineKeptMatch). A match's refinement ranks its view among the matches of the same place
// (a frame's dozen matches are mostly one object seen from neighbouring views); one far behind
// after three iterations did not come first on the recall bench (lead 0.05 lost a frame in 240,
// 0.1 none) and the ranking costs a quarter less.
constexpr int kRankingFirstIterations = 3;
constexpr double kRankingLead = 0.1;
std::vector<RefinedMatch> RefineForRanking(const SearchModels& models, const std::vector<Match>& matches, const GradientLevel& level,
                                           const CameraIntrinsics& k, double max_overlap);

// The points match-online ranks its search matches' refinements on, at most (views of full
// resolution have 500-1,000; ranking on 240 of the 300-400 of a half-resolution view lost frames).
constexpr std::size_t kRankingPoints = 480;

// Up to two rounds: the view nearest to the refined pose, if another, refined from that pose; its
// result replaces `r` unless it scores lower on the image.
void RefineFromNearestViews(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
                            const RefineOptions& options = {});

// A move of the object that a local refinement does not make: turned about the centre its views
// look at, about its up axis (z of the model), or tilted about the axis across that and the line
// of sight (the latitude it is seen from changes; the axis is taken from the pose being moved);
// or its centre moved along its line of sight (seen nearer or further).
struct ObjectTurn {
  enum class Kind { kUp, kTilt, kDistance };
  Kind kind = Kind::kUp;
  double amount = 0;  // radians; for kDistance the change of distance over the distance
  bool none() const { return amount == 0; }
};

// `pose` (camera from object) moved by `turn` about `centre` (object frame: the centre the
// model's views look at).
Eigen::Isometry3d TurnedPose(const Eigen::Isometry3d& pose, const Eigen::Vector3d& centre, const ObjectTurn& turn);

// Whether a refined turn replaces the pose it was turned from. The score is a mean over the points
// a view shows, so it does not count against a pose what its view leaves out: a mug turned with
// its handle behind the body shows fewer edges and can outscore the true pose, whose handle edges
// are partly hidden or blurred, by a few hundredths. So of two poses more than kTieApartRad apart
// whose scores are within kTieScore, the one whose points agree with more of the image (score x
// points: the sum of agreements) wins; otherwise, and for poses nearer than that (the same pose
// seen from a neighbouring view), the higher score. On the 90-frame hidden sets of the recall bench
// the generated mug went 0.79 -> 0.83 (false positives per 100 frames 17.8 -> 12.2), the YCB mug,
// teapot and pitcher unchanged, as were the 30-frame sets (unoccluded and hidden); kTieScore 0.03 to
// 0.06 gave the same. As the choice among a round's turns too (their subset's score times all
// their points), 90-frame recall was the same (YCB mug false positives 10.0 -> 7.8) and the
// 30-frame sets 7.23 -> 7.30, but the demo's first frame put a place of clutter before the mug
// (belief 0.661 against 0.650; 0.593 against 0.661 without): not there. Used as the rivals' choice
// (RefineKeptRivals), it lost a teapot and a pitcher frame for one YCB frame: not there either.
constexpr double kTieScore = 0.04;
constexpr double kTieApartRad = 5 * M_PI / 180;
bool TurnReplaces(const RefinedMatch& turned, const RefinedMatch& current);

// How far sideways (pixels) a turned pose of `r` is looked for: a fifth of the object's radius in
// the image in steps of 4 px, 12 to 24 (12 for the recall bench's mugs at 0.5-0.9 m, 16-20 for
// its pitcher and teapot).
int TurnReachPx(const SearchModels& models, int model, const RefinedMatch& r);

// The pose turned by each of `turns`, each placed sideways (TurnReachPx) and refined from the view
// nearest to it; the best-scoring one replaces `r` if TurnReplaces says so, or else the next one
// if it scores higher; then again from there, up to `max_rounds` rounds while a turn wins (an
// object whose body repeats every few tens of degrees, a faceted pitcher, can sit a turn or two
// off). From the second round on, no turn races the turns and must lose, and the rounds together
// move the object at most three reaches across the image. Table-top objects
// turn about the up axis, and the parts that tell the turn (a mug's handle) are few of the edge
// points: a local refinement does not move them across, and the score of a turned pose tells.
// With `near_gap`: the best score (on its refined subset) of the last round's up turns of at most
// kNearUpTurnRad less the score of the pose as that round found it; -1 when it refined none.
constexpr int kTurnRounds = 5;
constexpr double kNearUpTurnRad = 16 * M_PI / 180;
void RefineTurns(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
                 const std::vector<ObjectTurn>& turns, const RefineOptions& options = {}, int max_rounds = kTurnRounds, double* near_gap = nullptr);

// The up-axis angle settled between the turns' 8-degree steps. About the up axis the refinement
// holds a mug only within about 2 degrees of its true angle: further off, the handle's edges lie
// beyond Tukey's c and the body's do not tell the angle, so it stays where it starts (the
// unoccluded generated mug of the recall bench, frame 18: started 4.5, 6.5 and 8.5 degrees off it
// ended 5.7, 6.6 and 9.6 off scoring 0.81-0.82 against 0.87 at the truth, which it reached from
// 0.5, 1.6 and 3.6 off, not from 2.5).
// So the pose turned by every kSettleStepDeg to +-kSettleReachDeg, each placed sideways as the
// turns are and ranked by that fit; the kSettleRefined best and the unturned one refined for
// kSettleIterations on their subset; the best, when it leads the unturned one by kSettleLead,
// refined on all its points (and from its nearest views), replaces `r` when it leads it by
// kSettleLead too. match-online runs it after RefineTurns when the last round's near up turns
// (kNearUpTurnRad) came within kSettleGate of the pose (the angle is still open); 0.4 ms where it
// runs, in a fifth of the bench_match frames. On the recall bench's 90-frame sets (seed 11) and
// 30-frame sets (seed 7), unoccluded and hidden, 16 in all: 5 frames more found, none lost
// (generated mug unoccluded 0.978 -> 1.000, YCB mug hidden 0.800 -> 0.811, the 30-frame pitcher
// unoccluded 0.967 -> 1.000 and hidden 0.933 -> 0.967); every angle refined briefly instead of
// the best few by fit: as many frames at twice the cost; without the gate as many, 0.4 ms a frame
// on bench_match; the gate against the round's control instead of the pose: 3 frames; no leads
// (any gain kept): frames lost under occlusion (the 30-frame hidden mug 0.933 -> 0.867).
constexpr int kSettleReachDeg = 12;
constexpr int kSettleStepDeg = 2;
constexpr std::size_t kSettleRefined = 4;
constexpr int kSettleIterations = 3;
constexpr double kSettleLead = 0.02;
constexpr double kSettleGate = 0.05;
void SettleUpAngle(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r);

// The turns match-online tries (unless --no-up-turns): about the up axis +-8 to 96 degrees in
// steps of 8 (a mug refined 70-80 degrees off, its handle on the wrong side, came back only in
// one round reaching that far: to 48 degrees the first round's best turn led further off, and the
// next round stopped there); tilts of +-6 and 12 degrees and distances +-6 and 12% off. A partly
// hidden object is often matched on the coarse levels from a latitude 10-20 degrees off or at a
// distance 10% off (a teapot at 0.81 m matched at 0.89), which the refinement does not cross.
// On the 90-frame hidden sets (teapot, pitcher, YCB mug, mug): up-axis turns only 0.61, 0.73,
// 0.63, 0.76; with the tilts 0.68, 0.73, 0.67, 0.76 (+-8 / 16 and +-8 / 16 / 24 degrees did as
// well but for the YCB mug); with the distances too 0.78, 0.80, 0.69, 0.76 (+-4 / 8 / 12%: 0.79,
// 0.80, 0.68, 0.78; +-4 / 8%: 0.76, 0.80, 0.68, 0.77).
const std::vector<ObjectTurn>& KeptMatchTurns();

// Whether two matches are at one place: of one model, their search boxes overlapping by more than
// `max_overlap` (box IoU). The ranking's lead, the choice of detections and their rivals all go by it.
inline bool SamePlace(const Match& a, const Match& b, double max_overlap) { return a.model == b.model && BoxIoU(a.box, b.box) > max_overlap; }

// The detections kept among refined matches (`count` of them, `match(i)` and `pose(i)`): per
// model, places strongest first by place score (RefinedPose::place_score), each not overlapping
// a stronger one's search box by more than `max_overlap` (box IoU), at most `num_matches` per
// model (0: any number); at each place, the match among those overlapping it that scores best
// (Steger's score: the view, or the turn, that explains the place best; the place score ranks
// views of one place worse, a mug's handle being thin). Their indices, in that order.
std::vector<std::size_t> ChooseDetections(const std::function<const Match&(std::size_t)>& match, const std::function<const RefinedPose&(std::size_t)>& pose,
                                          std::size_t count, double max_overlap, int num_matches);

// The search options match-online (and bench_match) search with when the matches are refined:
// 16 matches per one asked for, overlapping ones too. On coarse stored levels a wrong view (another
// distance or turn) can outscore the right one at the same place, which then only the refined
// score on the full image tells apart; so the ranking, the overlap test and the count are
// applied after refinement (with `options`' own max_overlap and num_matches).
constexpr int kSearchMatchesPerMatch = 16;
SearchOptions SearchOptionsForRefinement(const SearchOptions& options);
// The gradient pyramid match-online (and bench_match) build of a frame: `levels` deep, the search's
// min_contrast, the refined score's score_contrast, the full-resolution level made where it is read
// (GradientPyramidOptions::lazy_finest).
GradientPyramidOptions PyramidOptionsForMatching(int levels, float min_contrast, float score_contrast = kDefaultScoreContrast);

// What a detection that match-online keeps goes through after RefineMatch (bench_match times the
// same): refined on all its points if it was on a subset, RefineFromNearestViews, then with
// `up_turns` RefineTurns over KeptMatchTurns (and SettleUpAngle when its near turns came within
// kSettleGate), then the pose is polished: refined from there
// with interpolated edges (RefineOptions::interpolate) and Tukey's c narrowing to kPolishTukeyPx.
// The score stays the one before the polish: the polish moves the points by tenths of a pixel,
// and the score, read at the nearest pixels, by a few hundredths with them, which would make
// detections near --min-refined-score come and go. On the bench's 30 frames of the YCB mug at
// 0.6-0.67 m the median translation error went 2.6 -> 0.7 mm (distance 0.42% -> 0.11% short)
// and the rotation 0.33 -> 0.23 degrees; c 0.6 / 0.85 gave 0.8 mm, 20 iterations 0.6 mm.
constexpr double kPolishTukeyPx = 0.7;
// Its iterations, every one run (no convergence test): 10 -> 6 gave the bench's frames a median
// rotation error of 0.22 degrees against 0.24 and translation 0.10% of the distance both (90th
// percentile 0.25% against 0.24%; 4 iterations: 0.11%), and took 0.2 ms a frame off the kept
// refinement (2.4 -> 2.2 ms on one thread).
constexpr int kPolishIterations = 6;
// The options of that polish: from a 2 px search range, interpolated edges, Tukey's c narrowing
// to kPolishTukeyPx, kPolishIterations iterations.
RefineOptions PolishOptions();
void RefineKeptMatch(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r, bool up_turns);

// With the frame's depth (of camera `k`): a kept pose whose points the depth sees through
// (CheckFreeSpace's share above kSeenThroughShare: a mug turned with its handle out over the table,
// or in front of its body, where the frame sees the table or the body behind) is turned about its
// up axis all round in kDepthTurnDeg steps and raced (RaceTurns: placed sideways, ranked by fit,
// the kDepthTurnsRefined best and the unturned pose refined on a subset); best subset score first,
// each is refined on all its points, from its nearest views, settled (SettleUpAngle: a turn
// 4 degrees off a teapot's true angle is still seen through at its spout) and polished, and the
// first that the depth does not see through replaces the pose (`r` is a polished pose, as
// RefineKeptMatch leaves it). False when none does: no pose of the model there
// agrees with the depth (a place of clutter the model fits, or a view of another object).
// Measured on the recall bench's fresh 300-frame hidden sets (seeds 31 / 23) with the renderer's
// depth (and a refuted detection's rivals tried, RefineKeptRivals): recall of the YCB mug,
// generated mug, teapot, pitcher 0.867 / 0.887, 0.853 / 0.867, 0.947 / 0.963, 0.917 / 0.950 ->
// 0.900 / 0.927, 0.897 / 0.887, 0.953 / 0.967, 0.940 / 0.967, false positives per 100 frames summed
// 35.0 / 29.3 -> 17.3 / 16.0 (unoccluded, seed 23: 0.990, 0.993, 1.000, 0.997 -> 0.993, 0.997,
// 1.000, 1.000, no false positive; without the rivals the hidden sets' recall summed 3.659 / 3.717
// for 15.7 / 15.0 false positives: of the 30 refuted frames the rivals turned into detections, 21
// were right). What is left of the mugs' is mostly a handle the occluder hides: turned behind the
// body it agrees with the depth as well. The share 0.01 against 0.02 / 0.05 /
// 0.08 (the first agreeing turn by its subset, unsettled): 3.644 against 3.640 / 3.624 / 3.610
// recall summed (seed 31), 14.4 against 16.3 / 21.3 / 24.0 false positives; the window
// (kNearestDepthPx) 2 against 3 / 4: 3.644 / 3.637 / 3.624. Keeping a pose no turn beats by less
// than 0.05 in score when it is seen through by at most 5% or 10%: fewer found, more false; 12
// refined or turns every 6 degrees: 3.686 / 3.687 against 3.690 (seed 31), no fewer false.
constexpr double kSeenThroughShare = 0.01;
constexpr int kDepthTurnDeg = 8;
constexpr std::size_t kDepthTurnsRefined = 8;
bool ReconcileWithDepth(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, const DepthFrame& depth,
                        RefinedMatch* r);

// Whether a refined pose lies in the pack's pose range (SearchModels::pose_range), with slack:
// its distance (camera to the centre the views look at) within kRangeDistanceSlack of the range's
// ends, its latitude and longitude (of the camera about that centre, object frame) within their
// slacks (the longitude's an angle on the sphere of views: 15 / cos(latitude) of longitude). The search tries only views of the range, but the refinement and the turns move poses
// freely, and clutter is often fitted best by the model made smaller, tilted off the table or
// turned to where no view looks from (a stool's legs and top taken for a mug at 1.02 m with the
// range ending at 0.9 m; pitchers tilted to 6-9 degrees of latitude with the range starting at
// 20). The angles' slacks are the largest errors of right detections (MSPD <= 10 px) on the
// fresh seed-31 hidden sets, with a margin: latitude 3.4 degrees, longitude 14 (a mug's turn).
// With the rivals tried after it (RefineKeptRivals), 5% / 5 / 5 degrees gave those sets 3.597 /
// 31.0 against 8% / 5 / 15's 3.597 / 31.4. The distance's slack was 8% (the largest distance
// error, 7%), but what it must let through is a right detection's distance beyond the range's
// ends, which is less: on seed 7's 300-frame sets (hidden and unoccluded) 1% lost one frame in
// 300 of three of the four, 2% none; 3% kept every set's recall but one frame of seed 23's hidden
// generated mug and took the frames with the target absent (the recall bench's last lines) from
// 102 / 107 / 107 to 80 / 82 / 80 detections (seeds 7 / 31 / 23; the pitcher's pack fits a mug
// as a pitcher at the range's far end: 51-59 -> 37-42): a vessel of another size fitted as the
// pack's object stands beyond the range. Latitude 3 degrees gave seed 7's absent frames 71, but
// 1.5 lost a right detection: kept at 5.
constexpr double kRangeDistanceSlack = 0.03;
constexpr double kRangeLatitudeSlackRad = 5 * M_PI / 180;
constexpr double kRangeLongitudeSlackRad = 15 * M_PI / 180;
bool InPoseRange(const SearchModels& models, int model, const RefinedMatch& r);

// The lowest final place score (RefinedPose::place_score: the mean |cos|^16 of the points at the
// polished pose) of a detection match-online reports (--min-place-score), besides its score. A
// model refined onto clutter finds an edge of about its direction under most of its points, so
// Steger's mean |cos| gives it the score of a detection (edges of random directions give 2 / pi,
// 0.64, where they are strong); few of them agree to a few degrees, which |cos|^16 counts (random
// directions: 0.2). On the recall bench's frames with the target absent (each pack on the hidden
// set of a model of another label), most of what is reported is such a fit: a stool's legs and top
// or a box's edge and checks taken for a mug at 0.74-0.78. Chosen on seed 7's 300-frame sets
// (which tuned nothing else here): the lowest place score of a right detection (MSPD <= 10 px)
// was 0.393 (the YCB mug up to 25% hidden; the generated models 0.44-0.46; unoccluded 0.52 and
// up), so 0.35 leaves a tenth of it. On fresh sets (seeds 31 / 23, hidden and unoccluded) recall
// is the same on all sixteen, the hidden sets' false positives 28.0 / 23.3 -> 27.3 / 23.3 per 100
// frames summed over the four, and with the target absent 12.3 / 11.4 -> 8.9 / 8.9 detections
// per 100 frames (seed 7: 11.0 -> 8.5): the teapot's pack on the pitcher's frames 11 / 11 -> 1 / 0
// in 300, the YCB mug's on the teapot's 23 / 13 -> 6 / 0; the generated mug's on the teapot's
// 51 / 51 -> 43 / 48 and the pitcher's on the YCB mug's 62 / 62 -> 57 / 59 stay: a flower pot or
// the other vessel fits them as well as a mug or pitcher of the pack's own would.
inline constexpr double kDefaultMinPlaceScore = 0.35;
// The lowest final score (Steger's) of a detection match-online reports (--min-refined-score).
inline constexpr double kDefaultMinRefinedScore = 0.6;
// Whether a kept detection's final pose is reported with those thresholds.
inline bool Reported(const RefinedPose& p, double min_score = kDefaultMinRefinedScore, double min_place_score = kDefaultMinPlaceScore) {
  return p.score >= min_score && p.place_score >= min_place_score;
}

// A kept detection's rivals: the ranking's score (RefineForRanking: a subset, few iterations)
// often puts a view that RefineKeptMatch would take to the truth a few hundredths behind another
// at the same place, most of all with the object partly hidden (YCB mug up to 25% hidden, 90
// frames: of 10 frames where the true pose outscored the reported one, 8 had a match at the place,
// ranked 2nd to 8th, that RefineKeptMatch took to the truth). So when the kept detection ends
// under kSureScore, the kept refinement runs for its rivals too and the best final score wins.
// The rivals of matches[kept]: the matches of its model whose search boxes overlap its box by
// more than `max_overlap` and whose ranking score (`ranking_scores`, one per match) is at least
// its own less kRivalMargin, and those elsewhere within kOtherPlaceMargin of it (a partly hidden
// object's place a hair behind a place of clutter: YCB mug frame 38, 0.558 against 0.567),
// except at the places of the other detections kept (`also_kept`: with several matches asked
// for, each keeps its own place); matches[kept] first, then best first, at most kKeptRivals in all.
// On the four 90-frame hidden sets of the recall bench (generated mug, YCB mug, teapot, pitcher)
// recall went 0.77 / 0.69 / 0.86 / 0.83 -> 0.79 / 0.79 / 0.93 / 0.89; without kSureScore (every
// detection's rivals refined) 0.82 / 0.79 / 0.94 / 0.89, but the bench_match frames took three
// times as long (their detections end at 0.70-0.83; with kSureScore 0.7 they take 8% longer,
// with 0.75 twice as long). At most 4 rivals within 0.1: 0.79 / 0.76 / 0.92 / 0.88.
constexpr std::size_t kKeptRivals = 8;
constexpr double kRivalMargin = 0.15;
// On the 90-frame hidden sets, rivals elsewhere within 0.02 / 0.05 / 0.1: pitcher 0.911 -> 0.922 /
// 0.933 / 0.933, generated mug 0.900 / 0.900 / 0.889, YCB mug 0.800 throughout (false positives
// 11.1 -> 11.1 / 12.2 / 12.2), teapot unchanged.
// On the place score (RefinedPose::place_score), 0.03 / 0.08: the fresh seed-31 hidden sets'
// recall summed 3.576 / 3.580 against 0.05's 3.584.
constexpr double kOtherPlaceMargin = 0.05;
constexpr double kSureScore = 0.7;
// Sure by the place score too (unsure under 0.55: a pose that scores well but whose points agree
// less sharply is often another view or turn at its place; refining only the rivals elsewhere for
// it found nothing more): on fresh 300-frame hidden sets (seeds 31 / 23) recall summed 3.584 /
// 3.667 -> 3.624 / 3.680 (the generated mug 0.853 -> 0.877 / 0.867 -> 0.880), false positives
// 35.0 / 29.3 -> 31.0 / 28.0 per 100 frames, the recall bench's 16 sets a frame fewer,
// bench_match's kept refinement 0.2 ms slower; but the demo's first frame then chose the table
// whose legs and top look like a mug (14 models there, belief 0.84 against the mug's 0.76; with
// the beliefs summing place scores 0.61 against 0.56). At 0.5: 3.600 / 3.661. Not taken.
// Whether a kept detection's final pose is sure: its score at least kSureScore.
inline bool KeptIsSure(const RefinedPose& p) { return p.score >= kSureScore; }
std::vector<std::size_t> KeptRivals(const std::vector<Match>& matches, const std::vector<double>& ranking_scores, std::size_t kept, double max_overlap,
                                    const std::vector<std::size_t>& also_kept = {});
// RefineKeptMatch for rivals[0] (the kept detection), and when it ends under kSureScore for the
// others too; the index of the one with the best final place score (RefinedPose::place_score),
// but of two at the kept one's place (`at_kept_place`, one flag per rival; none without) the best
// final score; the first of equal ones. It alone is polished (the others are left before their
// polish). Rivals not needed are left as they were.
// With `depth`, the winner is then reconciled with it (ReconcileWithDepth, which may turn it);
// refuted, the other rivals are refined (those that were not) and reconciled, best place score
// first, and the first that agrees wins; kRefuted when none does (or there are no rivals). A
// winner outside the pack's pose range (InPoseRange) is refuted with no rivals tried: on the fresh
// hidden sets (seeds 31 / 23, summed over the four) the false positives went 35.0 / 29.3 -> 28.0 /
// 23.3 per 100 frames with the same recall (3.584 / 3.667); trying the rivals, as for the depth,
// found a few more (3.597 / 3.683) for more false (31.4 / 25.0), and in the demo's scene put the
// votes of the models that fit the mug only tilted on clutter (the second hypothesis' beliefs
// 0.35-0.73 against 0.14-0.73). With depth: 3.690 / 3.748 -> 3.684 / 3.744 for 17.3 / 16.0 ->
// 13.7 / 13.7.
constexpr std::size_t kRefuted = std::size_t(-1);
std::size_t RefineKeptRivals(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, std::vector<RefinedMatch>* rivals,
                             bool up_turns, const std::vector<bool>& at_kept_place = {}, const DepthFrame* depth = nullptr);
// Both, as match-online and bench_match run them: matches[kept] and its rivals among `matches`,
// `ranked(i)` the ranking's refinement of matches[i] (its place score the ranking score that
// KeptRivals reads: the margins above were measured on Steger's score and kept); the winner's
// refinement in *out and its index into `matches` returned.
std::size_t RefineKeptWithRivals(const SearchModels& models, const std::vector<Match>& matches, const std::function<const RefinedMatch&(std::size_t)>& ranked,
                                 std::size_t kept, double max_overlap, const GradientLevel& level, const CameraIntrinsics& k, bool up_turns, RefinedMatch* out,
                                 const std::vector<std::size_t>& also_kept = {}, const DepthFrame* depth = nullptr);

}  // namespace protofind
