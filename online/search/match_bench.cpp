// bench_match: match-online's search against OpenCV's LINE-2D (cv::linemod, opencv_contrib) on
// the same frames, with LINE-2D templates made from the same views.
//
//   bench_match PACK.h5 BOP_SCENES_DIR [--frames N] [--repeat N]
//
// The pack's finest level must be level 0 (full resolution) with roll 0 (LINE-2D has no in-plane
// rotation search); each of its views becomes one LINE-2D template of the default detector
// (getDefaultLINE: gradient modality, pyramid T = {5, 8}) through addSyntheticTemplate, with 63
// of the view's features (LINE-2D's own default count) on each of its two pyramid levels. A frame
// counts as found when the best detection's object centre lies within 10 px of the truth. Prints
// per-frame times of both on one thread, ours on two threads (each the fastest of --repeat passes),
// both recalls and our time per stage; and ours on two threads as match-online matches a stream
// of frames (two frames in flight, --frames-in-flight): frames per second rather than the latency
// of one.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/rgbd/linemod.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "common/error.h"
#include "common/json_file.h"
#include "formats/view_pack.h"
#include "online/io/frame_source.h"
#include "online/refine/match_refinement.h"
#include "online/search/gradient_pyramid.h"
#include "online/search/shape_search.h"

namespace fs = std::filesystem;
using namespace protofind;

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct Frame {
  cv::Mat image;
  Eigen::Isometry3d truth;  // camera from object, metres
};

cv::Ptr<cv::linemod::Detector> MakeLineModDetector(const SearchModels& models, std::vector<cv::Point2f>* centres) {
  auto detector = cv::linemod::getDefaultLINE();
  const int levels = detector->pyramidLevels();
  const auto& views = models.models[0].levels.front().views;
  for (const auto& v : views) {
    // 63 features spread over the view's list, on each pyramid level (coordinates halved).
    std::vector<cv::linemod::Template> templates(static_cast<std::size_t>(levels));
    const auto& c = v.columns;  // offsets
    const std::size_t n = v.features.size(), keep = std::min<std::size_t>(n, 63);
    int min_x = 1 << 30, min_y = 1 << 30;
    for (std::size_t i = 0; i < n; ++i) {
      min_x = std::min(min_x, int(std::floor(c.dx[i])));
      min_y = std::min(min_y, int(std::floor(c.dy[i])));
    }
    for (int l = 0; l < levels; ++l) {
      auto& t = templates[std::size_t(l)];
      t.pyramid_level = l;
      int max_x = 0, max_y = 0;
      std::map<std::pair<int, int>, bool> used;
      for (std::size_t j = 0; j < keep; ++j) {
        const std::size_t i = EvenSubsetIndex(j, n, keep);
        const int x = int(std::floor((c.dx[i] - min_x) / (1 << l))), y = int(std::floor((c.dy[i] - min_y) / (1 << l)));
        if (used[{x, y}]) continue;
        used[{x, y}] = true;
        const int label = int(v.features[i].angle * 180 / M_PI / 22.5) & 7;
        t.features.emplace_back(x, y, label);
        max_x = std::max(max_x, x);
        max_y = std::max(max_y, y);
      }
      t.width = max_x + 1;
      t.height = max_y + 1;
    }
    detector->addSyntheticTemplate(templates, "object");
    centres->emplace_back(float(-min_x), float(-min_y));
  }
  return detector;
}

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 512 << 20);  // as match-online: freed frame buffers stay in the process
  mallopt(M_TRIM_THRESHOLD, 1024 << 20);
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_match PACK.h5 BOP_SCENES_DIR [--frames N] [--repeat N (3; the fastest pass counts)]\n");
    return 2;
  }
  try {
    int max_frames = 1 << 30, repeat = 3;
    for (int i = 3; i + 1 < argc; ++i) {
      if (std::string(argv[i]) == "--frames") max_frames = std::stoi(argv[i + 1]);
      if (std::string(argv[i]) == "--repeat") repeat = std::max(1, std::stoi(argv[i + 1]));
    }
    const SearchModels models(ReadViewPack(argv[1]), argv[1]);
    if (models.models.empty() || models.models[0].levels.front().level != 0) throw InputError(std::string(argv[1]) + ": the finest level must be 0");
    const auto& finest = models.models[0].levels.front();
    const CameraIntrinsics& k = models.camera;
    const Eigen::Vector3d centre = finest.views.front().centre_m();
    // Frames and their truth.
    const fs::path scene = fs::path(argv[2]) / "test/000001";
    const auto gt = ReadJsonFile(scene / "scene_gt.json");
    std::vector<Frame> frames;
    for (const auto& p : ImagesInFolder(scene / "rgb")) {
      if (int(frames.size()) >= max_frames) break;
      Frame f;
      f.image = cv::imread(p.string(), cv::IMREAD_COLOR);
      const auto& g = gt.at(std::to_string(std::stoi(p.stem().string())))[0];
      Eigen::Matrix3d r;
      for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = g["cam_R_m2c"][std::size_t(i)].get<double>();
      f.truth.setIdentity();
      f.truth.linear() = r;
      f.truth.translation() = Eigen::Vector3d(g["cam_t_m2c"][0].get<double>(), g["cam_t_m2c"][1].get<double>(), g["cam_t_m2c"][2].get<double>()) / 1000;
      frames.push_back(f);
    }
    auto truth_px = [&](const Frame& f) { return k.Project(f.truth * centre); };
    std::printf("pack: %zu views at level 0 (%s); %zu frames %dx%d\n", finest.views.size(), argv[1], frames.size(), k.width, k.height);

    // Ours: the search and the refinement of its best match, as match-online runs them.
    struct Stages {
      double pyramid = 0, search = 0, refine = 0, ranking = 0;  // ranking: the part of refine before RefineKeptMatch
      double made = 0;  // the full-resolution level's share made (GradientPyramidOptions::lazy_finest), summed over frames
    };
    // One frame, as match-online matches it: whether the frame's object was found.
    auto match_frame = [&](const Frame& f, bool turns, Stages* stages) {
      SearchOptions o;
      int levels = models.models[0].levels.back().level + 1;
      auto t = std::chrono::steady_clock::now();
      const auto pyramid = BuildGradientPyramid(f.image, PyramidOptionsForMatching(levels, o.min_contrast));
      stages->pyramid += Seconds(t);
      o.num_matches = 1;
      bool reported = false;
      Eigen::Vector2d at(-1e9, -1e9);
      t = std::chrono::steady_clock::now();
      const auto matches = Search(models, pyramid, SearchOptionsForRefinement(o));
      stages->search += Seconds(t);
      t = std::chrono::steady_clock::now();
      // As match-online: every match refined, the chosen one (ChooseDetections) and its rivals
      // refined again from their nearest views and (unless --no-up-turns) turned, and the best of
      // them kept (RefineKeptRivals).
      std::vector<RefinedMatch> all = RefineForRanking(models, matches, pyramid[0], k, o.max_overlap);
      stages->ranking += Seconds(t);
      const std::vector<std::size_t> chosen_ones = ChooseDetections([&](std::size_t i) -> const Match& { return matches[i]; },
                                                                    [&](std::size_t i) -> const RefinedPose& { return all[i].pose; }, all.size(), o.max_overlap, 1);
      if (!chosen_ones.empty()) {
        const std::size_t chosen = chosen_ones.front();
        RefinedMatch kept;
        reported = RefineKeptWithRivals(models, matches, [&](std::size_t i) -> const RefinedMatch& { return all[i]; }, chosen, o.max_overlap, pyramid[0], k, turns,
                                        &kept) != kRefuted &&
                   Reported(kept.pose);
        at = k.Project(kept.pose.camera_from_object * centre);
      }
      stages->refine += Seconds(t);
      stages->made += pyramid[0].MadeShare();
      return reported && (at - truth_px(f)).norm() <= 10;
    };
    // The frames one after the other, or (`in_flight` > 1) as match-online's stream: up to that
    // many frames matched at once, their threads shared.
    auto ours = [&](int threads, bool turns, int* found, Stages* stages, int in_flight = 1) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      cv::setNumThreads(threads);  // OpenCV's own loops (pyrDown, colour conversions) too; the LINE-2D passes set 1
      *found = 0;
      const auto start = std::chrono::steady_clock::now();
      if (in_flight <= 1) {
        for (const auto& f : frames) *found += match_frame(f, turns, stages) ? 1 : 0;
      } else {
        std::vector<Stages> per_frame(frames.size());
        std::size_t next = 0;
        tbb::parallel_pipeline(std::size_t(in_flight),
                               tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                                   [&](tbb::flow_control& fc) -> std::size_t {
                                                                     if (next == frames.size()) fc.stop();
                                                                     return next++;
                                                                   }) &
                                   tbb::make_filter<std::size_t, int>(tbb::filter_mode::parallel,
                                                                      [&](std::size_t i) { return match_frame(frames[i], turns, &per_frame[i]) ? 1 : 0; }) &
                                   tbb::make_filter<int, void>(tbb::filter_mode::serial_in_order, [&](int ok) { *found += ok; }));
        for (const auto& s : per_frame) {
          stages->pyramid += s.pyramid;
          stages->search += s.search;
          stages->refine += s.refine;
          stages->ranking += s.ranking;
          stages->made += s.made;
        }
      }
      return Seconds(start) / double(frames.size());
    };
    // LINE-2D on one thread, templates from the same views.
    std::vector<cv::Point2f> offsets;
    const auto build_start = std::chrono::steady_clock::now();
    auto detector = MakeLineModDetector(models, &offsets);
    const double build_s = Seconds(build_start);
    int found_lm = 0;
    auto line2d = [&] {
      cv::setNumThreads(1);
      found_lm = 0;
      const auto lm_start = std::chrono::steady_clock::now();
      for (const auto& f : frames) {
        std::vector<cv::linemod::Match> matches;
        detector->match({f.image}, 80.f, matches, {"object"});
        if (matches.empty()) continue;
        const auto& m = matches.front();  // the most similar
        const Eigen::Vector2d at(m.x + offsets[std::size_t(m.template_id)].x, m.y + offsets[std::size_t(m.template_id)].y);
        if ((at - truth_px(f)).norm() <= 10) found_lm++;
      }
      return Seconds(lm_start) / double(frames.size());
    };
    // Each timing is the fastest of `repeat` passes over the frames, the five kinds of pass taking
    // turns (shared machines are noisy, and slow down for seconds at a time: each kind sees the
    // slow spells alike).
    int found1 = 0, found2 = 0, found_plain = 0, found_stream = 0;
    Stages s1, s2, s_plain, s_stream;
    double t1 = 1e30, t2 = 1e30, t_plain = 1e30, t_stream = 1e30, t_lm = 1e30;
    auto keep_fastest = [&](int threads, bool turns, int* found, double* fastest, Stages* stages, int in_flight = 1) {
      Stages s;
      const double t = ours(threads, turns, found, &s, in_flight);
      if (t < *fastest) {
        *fastest = t;
        *stages = s;
      }
    };
    for (int pass = 0; pass < repeat; ++pass) {
      keep_fastest(1, true, &found1, &t1, &s1);
      keep_fastest(2, true, &found2, &t2, &s2);
      keep_fastest(2, true, &found_stream, &t_stream, &s_stream, 2);
      keep_fastest(1, false, &found_plain, &t_plain, &s_plain);
      t_lm = std::min(t_lm, line2d());
    }
    const double n = double(frames.size());
    std::printf("LINE-2D (cv::linemod, %d templates, made in %.2f s), 1 thread: %.1f ms per frame, recall %.3f\n", detector->numTemplates(), build_s,
                1000 * t_lm, found_lm / n);
    std::printf("match-online search + refinement, 1 thread: %.1f ms per frame, recall %.3f (%.1fx LINE-2D's speed)\n", 1000 * t1, found1 / n, t_lm / t1);
    std::printf("match-online search + refinement, 2 threads: %.1f ms per frame, recall %.3f (%.2fx one thread)\n", 1000 * t2, found2 / n, t1 / t2);
    std::printf("match-online stream, 2 threads, 2 frames in flight: %.1f ms per frame (throughput), recall %.3f (%.2fx one thread)\n", 1000 * t_stream, found_stream / n, t1 / t_stream);
    std::printf("match-online --no-up-turns, 1 thread: %.1f ms per frame, recall %.3f (%.1fx LINE-2D's speed; refinement %.1f ms)\n", 1000 * t_plain,
                found_plain / n, t_lm / t_plain, 1000 * s_plain.refine / n);
    for (const auto& [threads, s] : {std::pair{1, s1}, std::pair{2, s2}}) {
      std::printf("  stages on %d thread%s, ms per frame: pyramid %.1f, search %.1f, refinement %.1f (ranking the matches %.1f, the kept one %.1f)\n",
                  threads, threads > 1 ? "s" : "", 1000 * s.pyramid / n, 1000 * s.search / n, 1000 * s.refine / n, 1000 * s.ranking / n,
                  1000 * (s.refine - s.ranking) / n);
    }
    std::printf("  the full-resolution level made where read: %.0f%% of it per frame\n", 100 * s1.made / n);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_match: %s\n", e.what());
    return 3;
  }
}
