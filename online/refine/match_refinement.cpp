#include "online/refine/match_refinement.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace protofind {

namespace {

std::vector<EdgePoint> EdgePointsOf(const std::vector<SearchModels::Feature>& features, double roll_rad) {
  std::vector<EdgePoint> points;
  points.reserve(features.size());
  for (const auto& f : features) points.push_back({f.point_m.cast<double>(), double(f.angle) + roll_rad});
  return points;
}

}  // namespace

std::vector<EdgePoint> ViewEdgePoints(const SearchModels::View& view, double roll_rad) { return EdgePointsOf(view.features, roll_rad); }

std::vector<EdgePoint> ViewEdgePoints(const std::vector<SearchModels::Feature>& features, double roll_rad, std::size_t count) {
  return count < features.size() ? EdgePointsOf(EvenSubset(features, count), roll_rad) : EdgePointsOf(features, roll_rad);
}

std::vector<EdgePoint> MatchEdgePoints(const SearchModels& models, const Match& m) {
  return ViewEdgePoints(models.models[std::size_t(m.model)].levels.front().views[std::size_t(m.view)], m.rotation_rad);
}

int NearestView(const SearchModels& models, int model, const Eigen::Isometry3d& camera_from_object, double* roll_rad) {
  const auto& m = models.models[std::size_t(model)];
  const auto& views = m.levels.front().views;
  const Eigen::Vector3d eye = camera_from_object.inverse().translation();
  const int best = std::max(0, m.finest_views.Nearest(eye.normalized().cast<float>(), float(std::log(std::max(eye.norm(), 1e-9)))));
  // The pose's camera turned against the view's: its turn about the optical axis is the roll.
  const Eigen::Matrix3d turn = camera_from_object.linear() * views[std::size_t(best)].camera_from_object.linear().transpose();
  *roll_rad = std::atan2(turn(1, 0), turn(0, 0));
  return best;
}

RefinedMatch RefineMatch(const SearchModels& models, const Match& m, const GradientLevel& level, const CameraIntrinsics& k, const RefineOptions& options,
                         std::size_t max_points) {
  RefinedMatch out;
  out.view = m.view;
  out.points = MatchEdgePoints(models, m);
  out.on_subset = max_points > 0 && out.points.size() > max_points;
  out.pose = RefinePose(out.on_subset ? EvenSubset(out.points, max_points) : out.points, level, k, m.camera_from_object, options);
  return out;
}

std::vector<RefinedMatch> RefineForRanking(const SearchModels& models, const std::vector<Match>& matches, const GradientLevel& level,
                                           const CameraIntrinsics& k, double max_overlap) {
  RefineOptions stage1;
  stage1.iterations = kRankingFirstIterations;
  std::vector<RefinedMatch> out(matches.size());
  tbb::parallel_for(std::size_t(0), matches.size(), [&](std::size_t i) { out[i] = RefineMatch(models, matches[i], level, k, stage1, kRankingPoints); });
  // The second stage goes on where the first stopped: the same steps as one refinement.
  const RefineOptions stage2 = ContinuedAfter(RefineOptions{}, kRankingFirstIterations);
  std::vector<std::size_t> go_on;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (out[i].pose.converged) continue;
    bool led = false;
    for (std::size_t j = 0; j < matches.size() && !led; ++j) {
      led = j != i && out[j].pose.score > out[i].pose.score + kRankingLead && SamePlace(matches[i], matches[j], max_overlap);
    }
    if (!led) go_on.push_back(i);
  }
  // The second stage searches along the normals the first one derived at the match's pose (as
  // one refinement would): their 3D tangents from there.
  tbb::parallel_for(std::size_t(0), go_on.size(), [&](std::size_t j) {
    RefinedMatch& r = out[go_on[j]];
    std::vector<EdgePoint> points = r.on_subset ? EvenSubset(r.points, kRankingPoints) : r.points;
    for (auto& p : points) p.tangent_m = EdgeTangent(k, matches[go_on[j]].camera_from_object, p.point_m, p.normal_rad);
    r.pose = RefinePose(points, level, k, r.pose.camera_from_object, stage2);
  });
  return out;
}

void RefineFromNearestViews(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
                            const RefineOptions& options) {
  RefinedMatch& out = *r;
  // Twice at most: the second view's pose may look from nearer yet another.
  for (int round = 0; round < 2; ++round) {
    double roll = 0;
    const int nearest = NearestView(models, model, out.pose.camera_from_object, &roll);
    if (nearest == out.view) break;
    const auto& view = models.models[std::size_t(model)].levels.front().views[std::size_t(nearest)];
    std::vector<EdgePoint> points = ViewEdgePoints(view, roll);
    const RefinedPose again = RefinePose(points, level, k, out.pose.camera_from_object, options);
    // The nearer view's contours, unless they hold up worse on the image.
    if (again.score < out.pose.score) break;
    out.pose = again;
    out.view = nearest;
    out.points = std::move(points);
  }
}

namespace {

// The pose moved sideways (across the line of sight, at the object's depth) to where `points`
// fit the image's edge directions best, within `reach_px`: coarse steps of 4 px, then single
// pixels around the best. The fit is the mean |cos| between each point's edge normal and the
// image gradient under it, as in the search; `best_fit` gets the best one. Moves under 3 px are not
// made.
Eigen::Isometry3d PlaceSideways(const std::vector<EdgePoint>& points, const GradientLevel& level, const CameraIntrinsics& k,
                                const Eigen::Isometry3d& pose, int reach_px, double* best_fit) {
  struct Projected {
    int x, y;          // the pixel nearest to the projection
    std::ptrdiff_t at;  // its direction's index in the level's direction image
    float nx, ny;
  };
  std::vector<Projected> pts;
  pts.reserve(points.size());
  const std::size_t row = level.direction.step1();
  int x_lo = 1 << 30, x_hi = -(1 << 30), y_lo = 1 << 30, y_hi = -(1 << 30);
  for (const auto& p : points) {
    const Eigen::Vector3d c = pose * p.point_m;
    if (c.z() <= 1e-6) continue;
    const Eigen::Vector2d u = k.Project(c);
    const int x = int(std::lround(float(u.x()))), y = int(std::lround(float(u.y())));
    pts.push_back({x, y, std::ptrdiff_t(y) * std::ptrdiff_t(row) + 2 * std::ptrdiff_t(x), float(std::cos(p.normal_rad)), float(std::sin(p.normal_rad))});
    x_lo = std::min(x_lo, pts.back().x);
    x_hi = std::max(x_hi, pts.back().x);
    y_lo = std::min(y_lo, pts.back().y);
    y_hi = std::max(y_hi, pts.back().y);
  }
  *best_fit = 0;
  if (pts.empty()) return pose;
  level.Ensure(x_lo - reach_px - 2, y_lo - reach_px - 2, x_hi + reach_px + 2, y_hi + reach_px + 2);  // the coarse steps, then 2 px around
  const int w = level.direction.cols, h = level.direction.rows;
  const float* dir = level.direction.ptr<float>(0);
  auto fit = [&](int dx, int dy) {
    double sum = 0;
    if (x_lo + dx >= 0 && y_lo + dy >= 0 && x_hi + dx < w && y_hi + dy < h) {  // all inside: no test per point
      const std::ptrdiff_t shift = std::ptrdiff_t(dy) * std::ptrdiff_t(row) + 2 * std::ptrdiff_t(dx);
      for (const auto& p : pts) {
        const float* g = dir + (p.at + shift);
        sum += std::abs(p.nx * g[0] + p.ny * g[1]);
      }
      return sum;
    }
    for (const auto& p : pts) {
      const int x = p.x + dx, y = p.y + dy;
      if (x < 0 || y < 0 || x >= w || y >= h) continue;
      const float* g = dir + std::size_t(y) * row + 2 * std::size_t(x);
      sum += std::abs(p.nx * g[0] + p.ny * g[1]);
    }
    return sum;
  };
  int bx = 0, by = 0;
  double best = fit(0, 0);
  for (int dy = -reach_px; dy <= reach_px; dy += 4)
    for (int dx = -reach_px; dx <= reach_px; dx += 4) {
      const double v = fit(dx, dy);
      if (v > best) {
        best = v;
        bx = dx;
        by = dy;
      }
    }
  const int cx = bx, cy = by;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const double v = fit(cx + dx, cy + dy);
      if (v > best) {
        best = v;
        bx = cx + dx;
        by = cy + dy;
      }
    }
  *best_fit = best / double(pts.size());
  // Moves of a pixel or two are the refinement's to make (it does them sub-pixel).
  if (std::max(std::abs(bx), std::abs(by)) < 3) return pose;
  Eigen::Isometry3d moved = pose;
  const double z = pose.translation().z();
  moved.translation() += Eigen::Vector3d(bx * z / k.fx, by * z / k.fy, 0.0);
  return moved;
}

// How far PlaceSideways looks for a turned pose of `r`: kTurnReachFraction of the object's radius
// in the image (the farthest edge point of r's view from the centre), in steps of 4 px (the coarse
// steps; other reaches would move them), at least kMinTurnReachPx and at most kMaxTurnReachPx. A
// pose at a wrong angle about the up axis can lie well sideways of the true one: on the recall
// bench, the unoccluded pitcher (radius 95 px) 40 degrees off lay 15.6 px beside it, and its turn
// back fit the image only there (0.60, against at most 0.28 within 12 px). With 12 px for every
// object, that set's three wrong detections were all of that kind; with this reach (16-20 px for
// the pitcher and teapot, 12 for the mugs) they are found (0.967 -> 1.000), none lost on the
// 90-frame sets, one on the 30-frame hidden pitcher (0.967 -> 0.933: a wrong pose that outscores
// the truth found). The scaled reach for the turns over 30 degrees only: the pitcher 0.989; a
// fraction of 0.3: two of the generated mug's frames lost.
constexpr double kTurnReachFraction = 0.22;
constexpr int kMinTurnReachPx = 12, kMaxTurnReachPx = 24;

}  // namespace

int TurnReachPx(const SearchModels& models, int model, const RefinedMatch& r) {
  const auto& level = models.models[std::size_t(model)].levels.front();
  const auto& view = level.views[std::size_t(r.view)];
  const double distance_m = std::max(1e-6, (r.pose.camera_from_object * view.centre_m()).norm());
  const double radius_px = std::min(1e4, view.radius_px * double(1 << level.level) * view.distance_m / distance_m);
  return std::clamp(4 * int(std::lround(kTurnReachFraction * radius_px / 4)), kMinTurnReachPx, kMaxTurnReachPx);
}

namespace {
// Of a round's turns, the ones refined (best sideways fit first). With the tilts and distance
// steps (32 turns a round), 4, 6, 8 and 12 gave 3.02, 3.09, 3.15 and 3.17 as the sum of recall
// on the four 90-frame hidden sets; 8 costs 1.1 ms a frame more than 4 on the bench_match frames.
// The fit ranks the turns poorly: of the fresh seed-31 hidden sets' frames with a mug turned
// about its up axis, in 60% the true pose refined from the truth would replace the one reported,
// and the one turn towards it alone finds it in half of those. 12 / 20 / 32 refined: recall summed
// over the four sets 3.590 / 3.620 / 3.636 against 3.584 (false positives 35.0 -> 31.6 with 32),
// but 32 take the kept refinement on bench_match 2.2 -> 9.8 ms; all 32 only while the pose scores
// under 0.75: both fresh seeds 7.251 -> 7.300 with bench_match unchanged, but the hidden YCB mug's
// frames 52% slower (its poses score under that most of the time) and the mugs no better. Ranking
// by a brief refinement instead of the fit (4 iterations on kTurnFitPoints), finer turns (every
// 4 degrees), a spread of angles among the refined, the best of 4 or 8 tries instead of the first
// that wins, kTurnRefinePoints 120 or 480: all 3.57-3.59; the refined turns in 6 or 4 iterations
// (8, 12 or 16 of them): 3.54-3.58; ranked by the fit of only the points a turn puts where the
// pose as it is has none (within 2 px), alone or averaged with the fit: 3.52 / 3.56.
constexpr std::size_t kTurnsRefined = 8;
constexpr std::size_t kTurnRefinePoints = 240;  // the even subset a round's best-fitting turns are refined and compared on
// The points a turn is placed sideways with (an even subset; refined on kTurnRefinePoints). On the
// recall bench 60, 120, 160 and 240 gave recall sums of 6.40, 6.73, 6.47 and 6.63 of 8: within
// its noise but for 60; 120 for the time (24 turns a round).
constexpr std::size_t kTurnFitPoints = 120;
// How far under the pose's score the best turn's (refined on its subset) may fall and still be
// refined on all points: 0.05 changed no result on the recall bench, 0.02 lost a frame in 240.
constexpr double kTurnShortfall = 0.05;
// How many of a round's refined turns (best subset score first) are refined on all their points
// in turn until one replaces the pose. Only the first replaces it by TurnReplaces; the ones after
// it need a higher score (with the tie rule as well, the 90-frame hidden YCB mug lost a frame and
// gained a false positive). On the recall bench, 2 against 1: the unoccluded YCB mug's two wrong
// detections (turned 13 and 19 degrees; the best turn refined to a score under the pose's, the
// second one to the truth) found, none lost; 3 found no more. The time on bench_match unchanged:
// in a round's last try the second turn mostly falls short of the pose by kTurnShortfall or is
// the control.
constexpr int kTurnTries = 2;

// The indices of `turns`, best score first (equal scores in order, whatever the thread count).
std::vector<std::size_t> ScoreOrder(const std::vector<RefinedMatch>& turns) {
  std::vector<std::size_t> order(turns.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return turns[a].pose.score > turns[b].pose.score; });
  return order;
}

// A raced turn (its view and start pose, the view's roll) refined on all its points with
// `options`, then from its nearest views: how a turn that might win is refined before it is
// compared (TurnRound, ReconcileWithDepth).
void RefineOnAllPoints(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, double roll, RefinedMatch* t,
                       const RefineOptions& options = {}) {
  t->points = ViewEdgePoints(models.models[std::size_t(model)].levels.front().views[std::size_t(t->view)], roll);
  t->pose = RefinePose(t->points, level, k, t->pose.camera_from_object, options);
  RefineFromNearestViews(models, model, level, k, t, options);
}

// The race of a round of turns (TurnRound) and of SettleUpAngle's angles: the pose of `from` moved
// by each of `object_turns` about the centre its view looks at (object frame), the view nearest to
// it taken, and placed sideways (within TurnReachPx of `from`) where kTurnFitPoints of its edge
// points fit best; ranked by that fit, the `refined` best and the unturned one (a turn of 0)
// refined on kTurnRefinePoints with `options`, the others' scores -1.
// Each turn's subsets of edge points are taken from its view's features directly.
struct TurnRace {
  std::vector<RefinedMatch> turns;  // per turn: its view and its pose and score after the race
  std::vector<double> rolls;        // per turn: the roll of its view
};
TurnRace RaceTurns(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, const RefinedMatch& from,
                   const std::vector<ObjectTurn>& object_turns, std::size_t refined_count, const RefineOptions& options) {
  const auto& views = models.models[std::size_t(model)].levels.front().views;
  const Eigen::Isometry3d& pose = from.pose.camera_from_object;
  const Eigen::Vector3d centre = views[std::size_t(from.view)].centre_m();
  const int reach_px = TurnReachPx(models, model, from);
  TurnRace race;
  std::vector<RefinedMatch>& turns = race.turns;
  std::vector<double>& rolls = race.rolls;
  turns.resize(object_turns.size());
  rolls.resize(object_turns.size());
  auto subset = [&](std::size_t i, std::size_t count) { return ViewEdgePoints(views[std::size_t(turns[i].view)].features, rolls[i], count); };
  tbb::parallel_for(std::size_t(0), object_turns.size(), [&](std::size_t i) {
    const Eigen::Isometry3d turned = TurnedPose(pose, centre, object_turns[i]);
    RefinedMatch& t = turns[i];
    t.view = NearestView(models, model, turned, &rolls[i]);
    t.pose.camera_from_object = PlaceSideways(subset(i, kTurnFitPoints), level, k, turned, reach_px, &t.pose.score);
  });
  const std::vector<std::size_t> order = ScoreOrder(turns);  // by the fit
  std::vector<std::size_t> refined;
  for (std::size_t j = 0; j < order.size(); ++j) {
    if (j < refined_count || object_turns[order[j]].none()) {
      refined.push_back(order[j]);
    } else {
      turns[order[j]].pose.score = -1;  // out of the race
    }
  }
  tbb::parallel_for(std::size_t(0), refined.size(), [&](std::size_t j) {
    RefinedMatch& t = turns[refined[j]];
    t.pose = RefinePose(subset(refined[j], kTurnRefinePoints), level, k, t.pose.camera_from_object, options);
  });
  return race;
}

// One round of RefineTurns: whether a turn replaced `r`
// (an angle of 0 among `turns` is the control: no turn, which replaces nothing). `*near_gap`
// gets the best subset score of the round's refined up turns of at most kNearUpTurnRad less the
// score of `r` as the round found it (-1 when none was refined).
bool TurnRound(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
               const std::vector<ObjectTurn>& object_turns, const RefineOptions& options, double* near_gap) {
  // Each turn placed sideways where an even subset of its edge points (kTurnFitPoints) fits best
  // (the turn is about the middle of the bounding box, which a handle pulls off the body's axis,
  // so a turned body lands beside the image's). The few that fit best there are refined on a
  // subset of kTurnRefinePoints (the turns are compared with each other on it) with the full
  // number of iterations (a start some pixels off needs them before its score tells; refining
  // all twelve of the turns to 48 degrees cost twice as much for one frame in 240 of the recall
  // bench). The best of those is refined on all its points, then compared with the pose as it is,
  // and where it does not replace it the next best, up to kTurnTries (only those turns' points
  // are all made).
  TurnRace race = RaceTurns(models, model, level, k, *r, object_turns, kTurnsRefined, options);
  std::vector<RefinedMatch>& turns = race.turns;
  *near_gap = -1;
  for (std::size_t i = 0; i < turns.size(); ++i) {
    const ObjectTurn& t = object_turns[i];
    if (t.kind == ObjectTurn::Kind::kUp && !t.none() && std::abs(t.amount) <= kNearUpTurnRad && turns[i].pose.score >= 0) {
      *near_gap = std::max(*near_gap, turns[i].pose.score - r->pose.score);
    }
  }
  const std::vector<std::size_t> order = ScoreOrder(turns);
  for (std::size_t attempt = 0; attempt < std::min<std::size_t>(kTurnTries, order.size()); ++attempt) {
    RefinedMatch& turn = turns[order[attempt]];
    // No turn (the control) ahead of the rest, or nothing left in the race.
    if (turn.pose.score <= 0 || object_turns[order[attempt]].none()) return false;
    // A turn that scores well under the pose as it is (on its subset: within a few hundredths
    // of the score on all points) would lose: not refined further.
    if (turn.pose.score + kTurnShortfall < r->pose.score) return false;
    RefineOnAllPoints(models, model, level, k, race.rolls[order[attempt]], &turn, options);
    if (attempt == 0 ? TurnReplaces(turn, *r) : turn.pose.score > r->pose.score) {
      *r = std::move(turn);
      return true;
    }
  }
  return false;
}

}  // namespace

bool TurnReplaces(const RefinedMatch& turned, const RefinedMatch& current) {
  const double apart = Eigen::AngleAxisd(turned.pose.camera_from_object.linear() * current.pose.camera_from_object.linear().transpose()).angle();
  if (apart > kTieApartRad && std::abs(turned.pose.score - current.pose.score) <= kTieScore) {
    return turned.pose.score * double(turned.points.size()) > current.pose.score * double(current.points.size());
  }
  return turned.pose.score > current.pose.score;
}

Eigen::Isometry3d TurnedPose(const Eigen::Isometry3d& pose, const Eigen::Vector3d& centre, const ObjectTurn& turn) {
  Eigen::Isometry3d turned = pose;
  if (turn.kind == ObjectTurn::Kind::kDistance) {
    turned.pretranslate(turn.amount * (pose * centre));  // the centre along its line of sight
    return turned;
  }
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  if (turn.kind == ObjectTurn::Kind::kTilt) {
    const Eigen::Vector3d eye = pose.inverse() * Eigen::Vector3d::Zero();  // object frame
    axis = axis.cross(eye - centre).normalized();
  }
  Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
  about.translate(centre);
  about.rotate(Eigen::AngleAxisd(turn.amount, axis));
  about.translate(-centre);
  return turned * about;
}

void RefineTurns(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
                 const std::vector<ObjectTurn>& turns, const RefineOptions& options, int max_rounds, double* near_gap) {
  double gap = -1;
  // Each round may move the pose sideways by up to its reach (TurnReachPx), all of them together
  // by three times the first one's: a model that fits nowhere here would walk round by round onto
  // whatever fits it better nearby. (With the reach 12 px for every object, twice that, 24 px,
  // undid the turn that found a hidden pitcher on the recall bench; 32, 40 or 48 px or no bound at
  // all gave the same detections there as 36; with the reach scaled, 36 px and three times the
  // reach gave the same.) Every view of a model looks at the same centre.
  const Eigen::Vector3d centre = models.models[std::size_t(model)].levels.front().views[std::size_t(r->view)].centre_m();
  const Eigen::Vector2d anchor = k.Project(r->pose.camera_from_object * centre);
  const int drift_px = 3 * TurnReachPx(models, model, *r);
  // After the first round, the turns are raced against no turn at all (the pose as it is, placed
  // and refined the same way): a later round counts only where turning, not one more refinement
  // of the same pose, wins (repeated refinements creep up on a model that belongs elsewhere, and
  // a turn of a body of revolution is no turn).
  std::vector<ObjectTurn> with_control = {ObjectTurn{}};
  with_control.insert(with_control.end(), turns.begin(), turns.end());
  for (int round = 0; round < max_rounds; ++round) {
    RefinedMatch before = *r;
    if (!TurnRound(models, model, level, k, r, round == 0 ? turns : with_control, options, &gap)) break;
    if ((k.Project(r->pose.camera_from_object * centre) - anchor).norm() > drift_px) {
      *r = std::move(before);
      break;
    }
  }
  if (near_gap != nullptr) *near_gap = gap;
}

void SettleUpAngle(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r) {
  // Every angle raced as a round's turns are (0, the pose as it stands, placed the same way), the
  // best few and 0 refined briefly.
  std::vector<ObjectTurn> angles;
  for (int deg = -kSettleReachDeg; deg <= kSettleReachDeg; deg += kSettleStepDeg) angles.push_back({ObjectTurn::Kind::kUp, deg * M_PI / 180});
  RefineOptions brief;
  brief.iterations = kSettleIterations;
  const TurnRace race = RaceTurns(models, model, level, k, *r, angles, kSettleRefined, brief);
  const std::size_t best = ScoreOrder(race.turns).front();
  static_assert(kSettleReachDeg % kSettleStepDeg == 0, "the angles pass through 0");
  const std::size_t unturned = std::size_t(kSettleReachDeg / kSettleStepDeg);  // angles[unturned] is 0
  if (angles[best].none() || race.turns[best].pose.score < race.turns[unturned].pose.score + kSettleLead) return;
  RefinedMatch t;
  double roll = 0;
  t.pose.camera_from_object = race.turns[best].pose.camera_from_object;
  t.view = NearestView(models, model, t.pose.camera_from_object, &roll);
  RefineOnAllPoints(models, model, level, k, roll, &t);
  if (t.pose.score > r->pose.score + kSettleLead) *r = std::move(t);
}

RefineOptions PolishOptions() {
  RefineOptions polish;
  polish.search_px = 2;
  polish.final_tukey_px = kPolishTukeyPx;
  polish.interpolate = true;
  polish.converged_px = 0;
  polish.iterations = kPolishIterations;
  return polish;
}

namespace {

// RefineKeptMatch up to the polish.
void RefineKeptMatchUnpolished(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r,
                               bool up_turns) {
  if (r->on_subset) {
    r->pose = RefinePose(r->points, level, k, r->pose.camera_from_object);
    r->on_subset = false;
  }
  RefineFromNearestViews(models, model, level, k, r);
  if (!up_turns) return;
  double near_gap = -1;
  RefineTurns(models, model, level, k, r, KeptMatchTurns(), {}, kTurnRounds, &near_gap);
  if (near_gap >= -kSettleGate) SettleUpAngle(models, model, level, k, r);
}

// The pose reported: polished from where it stands, with interpolated edges and Tukey's c
// narrowing to kPolishTukeyPx, kPolishIterations (not stopped at the convergence test, whose jitter
// of a few hundredths of a pixel is worth a few hundredths of a degree); the score as it was.
void Polish(const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r) {
  const double score = r->pose.score, place_score = r->pose.place_score;
  r->pose = RefinePose(r->points, level, k, r->pose.camera_from_object, PolishOptions());
  r->pose.score = score;
  r->pose.place_score = place_score;
}

}  // namespace

void RefineKeptMatch(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, RefinedMatch* r, bool up_turns) {
  RefineKeptMatchUnpolished(models, model, level, k, r, up_turns);
  Polish(level, k, r);
}

bool ReconcileWithDepth(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, const DepthFrame& depth,
                        RefinedMatch* r) {
  auto agrees = [&](const std::vector<EdgePoint>& points, const Eigen::Isometry3d& pose) {
    return CheckFreeSpace(points, pose, k, depth).share() <= kSeenThroughShare;
  };
  if (agrees(r->points, r->pose.camera_from_object)) return true;
  // The pose as it is (placed and refined as the turns are), and turned all round.
  static const std::vector<ObjectTurn> turns = [] {
    std::vector<ObjectTurn> t = {ObjectTurn{}};
    for (int deg = kDepthTurnDeg; deg <= 180; deg += kDepthTurnDeg) {
      t.push_back({ObjectTurn::Kind::kUp, deg * M_PI / 180});
      if (deg < 180) t.push_back({ObjectTurn::Kind::kUp, -deg * M_PI / 180});
    }
    return t;
  }();
  TurnRace race = RaceTurns(models, model, level, k, *r, turns, kDepthTurnsRefined, {});
  for (std::size_t i : ScoreOrder(race.turns)) {
    RefinedMatch& t = race.turns[i];
    if (t.pose.score < 0) break;  // out of the race, as all after it
    RefineOnAllPoints(models, model, level, k, race.rolls[i], &t);
    SettleUpAngle(models, model, level, k, &t);
    Polish(level, k, &t);  // the pose reported is the polished one: tested as such (a small, far mug's polish can slide its handle off)
    if (!agrees(t.points, t.pose.camera_from_object)) continue;
    *r = std::move(t);
    return true;
  }
  return false;
}

std::vector<std::size_t> ChooseDetections(const std::function<const Match&(std::size_t)>& match, const std::function<const RefinedPose&(std::size_t)>& pose,
                                          std::size_t count, double max_overlap, int num_matches) {
  std::vector<std::size_t> order(count);
  for (std::size_t i = 0; i < count; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return match(a).model != match(b).model ? match(a).model < match(b).model : pose(a).place_score > pose(b).place_score;
  });
  auto overlap = [&](std::size_t a, std::size_t b) { return SamePlace(match(a), match(b), max_overlap); };
  std::vector<std::size_t> places, out;
  std::map<int, int> per_model;
  for (std::size_t i : order) {
    bool taken = false;
    for (std::size_t p : places) taken = taken || overlap(p, i);
    if (taken || (num_matches > 0 && per_model[match(i).model] >= num_matches)) continue;
    per_model[match(i).model]++;
    places.push_back(i);
    std::size_t best = i;  // the view at the place: the best score among those overlapping it (the first of equal ones)
    for (std::size_t j = 0; j < count; ++j) {
      if (overlap(i, j) && pose(j).score > pose(best).score && std::find(out.begin(), out.end(), j) == out.end()) best = j;
    }
    out.push_back(best);
  }
  return out;
}

std::vector<std::size_t> KeptRivals(const std::vector<Match>& matches, const std::vector<double>& ranking_scores, std::size_t kept, double max_overlap,
                                    const std::vector<std::size_t>& also_kept) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (i != kept && matches[i].model != matches[kept].model) continue;
    const bool at_its_place = SamePlace(matches[i], matches[kept], max_overlap);
    if (!at_its_place) {
      bool anothers = false;
      for (std::size_t j : also_kept) anothers = anothers || j == i || BoxIoU(matches[i].box, matches[j].box) > max_overlap;
      if (anothers) continue;
    }
    if (i == kept || ranking_scores[i] >= ranking_scores[kept] - (at_its_place ? kRivalMargin : kOtherPlaceMargin)) out.push_back(i);
  }
  std::stable_sort(out.begin(), out.end(), [&](std::size_t a, std::size_t b) {
    return (a == kept) != (b == kept) ? a == kept : ranking_scores[a] > ranking_scores[b];
  });
  if (out.size() > kKeptRivals) out.resize(kKeptRivals);
  return out;
}

std::size_t RefineKeptRivals(const SearchModels& models, int model, const GradientLevel& level, const CameraIntrinsics& k, std::vector<RefinedMatch>* rivals,
                             bool up_turns, const std::vector<bool>& at_kept_place, const DepthFrame* depth) {
  // Only the winner is polished (the scores compared are the ones before the polish).
  std::vector<RefinedMatch>& r = *rivals;
  if (r.empty()) return kRefuted;
  RefineKeptMatchUnpolished(models, model, level, k, &r[0], up_turns);
  auto refine_the_others = [&] {
    tbb::parallel_for(std::size_t(1), r.size(), [&](std::size_t i) { RefineKeptMatchUnpolished(models, model, level, k, &r[i], up_turns); });
  };
  std::size_t best = 0;
  const bool all_refined = r.size() > 1 && !KeptIsSure(r[0].pose);
  if (all_refined) {
    refine_the_others();
    // In order: the first of equal scores, whatever the thread count. Two at the kept one's place
    // compare by score, others by place score.
    for (std::size_t i = 1; i < r.size(); ++i) {
      const bool one_place = i < at_kept_place.size() && at_kept_place[i] && at_kept_place[best];
      if (one_place ? r[i].pose.score > r[best].pose.score : r[i].pose.place_score > r[best].pose.place_score) best = i;
    }
  }
  // The winner polished and tested: with the depth (which may turn it), then in the pose range.
  Polish(level, k, &r[best]);
  const bool agrees = depth == nullptr || ReconcileWithDepth(models, model, level, k, *depth, &r[best]);
  if (!InPoseRange(models, model, r[best])) return kRefuted;
  if (agrees) return best;
  // Refuted by the depth: the other rivals, best place score first, until one the depth agrees
  // with is in the range.
  if (!all_refined) refine_the_others();
  std::vector<std::size_t> others;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (i != best) others.push_back(i);
  }
  std::stable_sort(others.begin(), others.end(), [&](std::size_t a, std::size_t b) { return r[a].pose.place_score > r[b].pose.place_score; });
  for (std::size_t i : others) {
    Polish(level, k, &r[i]);
    if (ReconcileWithDepth(models, model, level, k, *depth, &r[i]) && InPoseRange(models, model, r[i])) return i;
  }
  return kRefuted;
}

bool InPoseRange(const SearchModels& models, int model, const RefinedMatch& r) {
  const PoseRange& range = models.pose_range;
  const Eigen::Vector3d centre = models.models[std::size_t(model)].levels.front().views[std::size_t(r.view)].centre_m();
  const Eigen::Vector3d eye = r.pose.camera_from_object.inverse().translation() - centre;  // object frame, from the centre
  const double distance = eye.norm();
  if (!(distance >= range.distance_min_m / (1 + kRangeDistanceSlack) && distance <= range.distance_max_m * (1 + kRangeDistanceSlack))) return false;
  const double latitude = std::asin(std::clamp(eye.z() / distance, -1.0, 1.0));
  if (latitude < range.latitude_min_rad - kRangeLatitudeSlackRad || latitude > range.latitude_max_rad + kRangeLatitudeSlackRad) return false;
  // The longitude's slack is an angle on the sphere of views: nearer the pole it spans more
  // longitude (at the pole all longitudes are one view).
  const double cos_latitude = std::cos(latitude);
  if (cos_latitude * M_PI <= kRangeLongitudeSlackRad) return true;
  const double slack = kRangeLongitudeSlackRad / cos_latitude;
  const double span = range.longitude_max_rad - range.longitude_min_rad;
  if (span >= 2 * M_PI - 2 * slack) return true;  // all round (with the slack)
  // The longitude from the range's middle, in [-pi, pi).
  const double middle = 0.5 * (range.longitude_min_rad + range.longitude_max_rad);
  const double from_middle = std::remainder(std::atan2(eye.y(), eye.x()) - middle, 2 * M_PI);
  return std::abs(from_middle) <= 0.5 * span + slack;
}

std::size_t RefineKeptWithRivals(const SearchModels& models, const std::vector<Match>& matches, const std::function<const RefinedMatch&(std::size_t)>& ranked,
                                 std::size_t kept, double max_overlap, const GradientLevel& level, const CameraIntrinsics& k, bool up_turns, RefinedMatch* out,
                                 const std::vector<std::size_t>& also_kept, const DepthFrame* depth) {
  std::vector<double> ranking_scores;
  for (std::size_t i = 0; i < matches.size(); ++i) ranking_scores.push_back(ranked(i).pose.place_score);
  const std::vector<std::size_t> rivals = KeptRivals(matches, ranking_scores, kept, max_overlap, also_kept);
  std::vector<RefinedMatch> rms;
  std::vector<bool> at_place;
  for (std::size_t i : rivals) {
    rms.push_back(ranked(i));
    at_place.push_back(i == kept || SamePlace(matches[i], matches[kept], max_overlap));
  }
  const std::size_t best = RefineKeptRivals(models, matches[kept].model, level, k, &rms, up_turns, at_place, depth);
  if (best == kRefuted) return kRefuted;
  *out = std::move(rms[best]);
  return rivals[best];
}

SearchOptions SearchOptionsForRefinement(const SearchOptions& options) {
  SearchOptions so = options;
  if (so.num_matches > 0) so.num_matches *= kSearchMatchesPerMatch;
  so.max_overlap = 1.0;
  return so;
}

GradientPyramidOptions PyramidOptionsForMatching(int levels, float min_contrast, float score_contrast) {
  GradientPyramidOptions o;
  o.levels = levels;
  o.min_contrast = min_contrast;
  o.score_contrast = score_contrast;
  o.lazy_finest = true;
  return o;
}

const std::vector<ObjectTurn>& KeptMatchTurns() {
  static const std::vector<ObjectTurn> turns = [] {
    std::vector<ObjectTurn> t;
    for (int deg = 8; deg <= 96; deg += 8) {
      t.push_back({ObjectTurn::Kind::kUp, -deg * M_PI / 180});
      t.push_back({ObjectTurn::Kind::kUp, deg * M_PI / 180});
    }
    for (int deg : {6, 12}) {
      t.push_back({ObjectTurn::Kind::kTilt, -deg * M_PI / 180});
      t.push_back({ObjectTurn::Kind::kTilt, deg * M_PI / 180});
    }
    for (double f : {0.06, 0.12}) {
      t.push_back({ObjectTurn::Kind::kDistance, -f});
      t.push_back({ObjectTurn::Kind::kDistance, f});
    }
    return t;
  }();
  return turns;
}

}  // namespace protofind
