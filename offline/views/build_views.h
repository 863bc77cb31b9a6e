#pragma once
// build-views: a model manifest (fetch-models or morph-models) and a pose range -> an HDF5 view
// pack holding, per model and pyramid level, the views' poses, hierarchy and visible edge
// features (Ulrich et al. PAMI 2012; Klank et al. ICRA 2009, III-D).
//
// The work is cut into units (one model, one level, a block of consecutive views). Every unit is
// rendered in parallel (TBB) and checkpointed to the parts folder (<out>.parts unless told), so
// that a killed build re-run with the same arguments renders only what is missing, and so that a
// cluster can split the units between tasks (--shard i/N, round robin) and merge-packs can join
// them. The pack is assembled by one writer from the units in a fixed order: its bytes do not
// depend on the thread count, the shard count or the order the units were finished in.
#include <atomic>
#include <filesystem>
#include <string>

#include "offline/views/edge_views.h"
#include "offline/views/view_sampling.h"

namespace protofind {

struct Shard {
  int index = 0, count = 1;  // this task builds the units u with u % count == index
  // "i/N"; UsageError for anything else.
  static Shard Parse(const std::string& text);
};

struct BuildViewsOptions {
  std::filesystem::path models;      // manifest.json or its folder
  std::filesystem::path pose_range;  // JSON or YAML pose range (direct or world form)
  std::filesystem::path out;         // the pack (.h5)
  std::filesystem::path parts_dir;   // checkpoints; empty: <out>.parts
  std::filesystem::path debug_dir;   // pictures of a sample of views; empty: none
  int debug_views = 6;               // per model
  int levels = 4;                    // pyramid levels the views serve
  int finest_level = -1;             // finest level stored; -1: the finest within max_views_per_level
  std::size_t max_views_per_level = 5000;   // a model needing more views on its finest level is left out
  std::size_t block_views = 512;     // views per work unit
  int threads = 0;                   // 0: all cores
  bool sharded = false;              // build only `shard`'s units, write no pack
  Shard shard;
  std::string shard_text;            // --shard as given; the command parses it into `shard`
  ViewSamplingOptions sampling;      // its levels / finest_level are taken from the fields above
  EdgeViewOptions edges;
  void Check() const;
  std::filesystem::path PartsDir() const;
  // The options that decide the pack's content, as JSON (cereal), stored in the pack.
  std::string ContentJson() const;
};

struct BuildViewsSummary {
  std::size_t models = 0, views = 0, features = 0;
  std::size_t left_out = 0;        // models that failed to load or do not fit the pose range
  std::size_t units = 0;           // of this task (all units when not sharded)
  std::size_t units_rendered = 0;  // the rest were finished by an earlier run
  double seconds = 0;
};

// A stop request (SIGTERM from Slurm, Ctrl-C): the unit in progress is discarded, the finished
// ones stay, and BuildViews throws an Error with ExitCode::kInterrupted.
std::atomic<bool>& BuildStopRequested();

BuildViewsSummary BuildViews(const BuildViewsOptions& options, const std::string& command_line);

// merge-packs: the pack from a parts folder whose units are all finished (by any number of
// shards); the same bytes as an unsharded build. InputError naming what is missing or mismatched.
BuildViewsSummary MergePacks(const std::filesystem::path& parts_dir, const std::filesystem::path& out);

// pack-info: what a pack holds, as text.
std::string DescribeViewPack(const std::filesystem::path& pack);

// verify: reads the pack (format, shapes, checksums), checks what the data mean (poses are
// rigid transforms at their stated distance, parents are valid, features lie in their level's
// image with directions in [0, pi)). InputError naming the model, level and view on the first
// problem.
std::string VerifyViewPack(const std::filesystem::path& pack);

}  // namespace protofind
