#include "offline/commands.h"

#include <pthread.h>

#include <csignal>
#include <iostream>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "common/json_file.h"
#include "common/log.h"
#include "formats/mesh_io.h"
#include "offline/align/morph_models.h"
#include "offline/database/make_database.h"
#include "offline/eval/evaluate.h"
#include "offline/scenes/render_scenes.h"
#include "offline/select/bench_selection.h"
#include "offline/select/selection.h"
#include "offline/sources/fetch.h"
#include "offline/sources/model_server.h"
#include "offline/views/build_views.h"

namespace protofind {
namespace {

// Flags shared by every command that runs the selection.
void AddSelectionFlags(CLI::App& app, SelectionOptions* o) {
  app.add_option("--k", o->k, "clusters for k-means (the paper uses 4)")->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--distance", o->distance, "histogram distance: l1-pdf, l1-cdf, chi2, bhattacharyya")
      ->capture_default_str()->check(CLI::IsMember({"l1-pdf", "l1-cdf", "chi2", "bhattacharyya"}));
  app.add_option("--bins", o->d2.bins, "D2 histogram bins")->capture_default_str()->check(CLI::Range(8, 1024));
  app.add_option("--pairs", o->d2.pairs, "D2 point pairs per model")->capture_default_str()->check(CLI::Range(1000, 100000000));
  app.add_option("--d2-range", o->d2.range, "D2 histogram range in mean distances")->capture_default_str()->check(CLI::Range(1.0, 10.0));
  app.add_option("--restarts", o->restarts, "k-means restarts")->capture_default_str()->check(CLI::Range(1, 10000));
  app.add_option("--seed", o->seed, "seed for D2 sampling and k-means")->capture_default_str();
  app.add_option("--grow", o->grow, "add models within grow x the median distance to the largest cluster's centre (0: plain largest cluster)")
      ->capture_default_str()->check(CLI::Range(0.0, 10.0));
  app.add_option("--join-distance", o->join_distance, "models this close to the largest cluster's centre always join")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--grow-quantile", o->grow_quantile, "quantile of the distances to the centre that --grow multiplies (0.5: the median)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
}

void AddAlignFlags(CLI::App& app, AlignOptions* o) {
  app.add_option("--samples", o->samples, "area-weighted surface samples per model")->capture_default_str()->check(CLI::Range(100, 10000000));
  app.add_option("--coarse-samples", o->coarse_samples, "source points while all 24 starts compete")->capture_default_str();
  app.add_option("--coarse-iterations", o->coarse_iterations, "ICP iterations per start in that phase")->capture_default_str();
  app.add_option("--refine-starts", o->refine_starts, "best starts continued at full density")->capture_default_str()->check(CLI::Range(1, 24));
  app.add_option("--max-iterations", o->max_iterations, "ICP iterations at full density")->capture_default_str();
  app.add_option("--tolerance", o->tolerance, "stop when the mean distance improves by less than this share")->capture_default_str();
  app.add_option("--trim", o->trim, "share of the farthest correspondences left out of each update")->capture_default_str()->check(CLI::Range(0.0, 0.5));
  app.add_flag("!--rigid", o->estimate_scale, "keep the D2 scale fixed (rigid ICP, as the paper)");
  app.add_option("--seed", o->seed, "sampling seed")->capture_default_str();
}

Command AlignModelsCommand(const std::string& cl) {
  return {"align-models", "align one model to another (D2 scale, centroid, 24 cube rotations, volumetric ICP)",
          [cl](CLI::App& app) {
            auto o = std::make_shared<AlignModelsOptions>();
            app.add_option("--source", o->source, "mesh to move")->required();
            app.add_option("--target", o->target, "mesh to align to")->required();
            app.add_option("--source-units", o->source_load.units, "units of the source file (auto, m, cm, mm, in, ft, number)")->capture_default_str();
            app.add_option("--source-up-axis", o->source_load.up_axis, "up axis of the source file")->capture_default_str();
            app.add_option("--target-units", o->target_load.units, "units of the target file")->capture_default_str();
            app.add_option("--target-up-axis", o->target_load.up_axis, "up axis of the target file")->capture_default_str();
            app.add_option("--json", o->json, "write the report here");
            app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
            AddAlignFlags(app, &o->align);
            return [o, cl] {
              const auto report = AlignModels(*o, cl);
              std::cout << JsonText(report["result"], 2) << "\n";
              PF_LOG_INFO("align-models: mean distance {:.3f} mm in {:.2f} s", 1000 * report["result"]["mean_distance_m"].get<double>(),
                          report["seconds"].get<double>());
              return 0;
            };
          }};
}

Command MorphModelsCommand(const std::string& cl) {
  return {"morph-models", "align inlier pairs of a selection and write morphed models with a manifest",
          [cl](CLI::App& app) {
            auto o = std::make_shared<MorphModelsOptions>();
            app.add_option("--selection", o->selection, "selection.json of select-models")->required();
            app.add_option("--out", o->out, "output folder (manifest.json, models/)")->required();
            app.add_option("--eps", o->morph.eps, "morph weight(s) in [0, 1]: 1 is the source, 0 the destination; repeat for a path")
                ->capture_default_str()->check(CLI::Range(0.0, 1.0));
            app.add_option("--pairs", o->pairs, "'all' inlier pairs, or ranks 'A-B,C-D' (source-destination)")->capture_default_str();
            app.add_option("--format", o->format, "mesh format of the morphs: ply or obj")->capture_default_str()->check(CLI::IsMember({"ply", "obj"}));
            app.add_option("--picture", o->picture, "side-by-side of source, morphs and destination (PNG)");
            app.add_option("--destination-samples", o->morph.destination_samples, "samples standing in for the destination surface")->capture_default_str();
            app.add_option("--warp-steps", o->morph.warp_steps, "steps of the non-rigid warp onto the destination")->capture_default_str()->check(CLI::Range(1, 100));
            app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
            AddAlignFlags(app, &o->align);
            return [o, cl] {
              const auto s = MorphModels(*o, cl);
              std::cout << "manifest: " << s.manifest.string() << "\npairs: " << s.pairs << ", morphs: " << s.morphs << "\n";
              if (!o->picture.empty()) std::cout << "picture: " << o->picture.string() << "\n";
              PF_LOG_INFO("morph-models: {} morphs of {} pairs in {:.1f} s", s.morphs, s.pairs, s.seconds);
              return 0;
            };
          }};
}

void AddBuildViewsFlags(CLI::App& app, BuildViewsOptions* o) {
  app.add_option("--pose-range", o->pose_range, "pose range file (JSON or YAML: direct ranges or a world description)")->required();
  app.add_option("--out", o->out, "view pack to write (.h5)")->required();
  app.add_option("--levels", o->levels, "pyramid levels the views serve")->capture_default_str()->check(CLI::Range(1, 8));
  app.add_option("--finest-level", o->finest_level, "finest level stored; -1: the finest within --max-views-per-level")->capture_default_str();
  app.add_option("--max-views-per-level", o->max_views_per_level, "a model needing more views on its finest level is left out")->capture_default_str();
  app.add_option("--pixel-step", o->sampling.pixel_step, "edge displacement between neighbouring views at their level, pixels")->capture_default_str();
  app.add_option("--crease-deg", o->edges.crease_deg, "faces meeting at this angle or more make an edge")->capture_default_str()->check(CLI::Range(0.0, 180.0));
  app.add_flag("!--keep-facets", o->edges.skip_facets,
               "keep creases at --crease-deg even where a model's bends cluster at facets just above it (by default its crease angle is raised above them)");
  app.add_option("--sample-step", o->edges.sample_step_px, "spacing of edge samples, pixels")->capture_default_str();
  app.add_option("--block-views", o->block_views, "views per work unit (the checkpoint and shard grain)")->capture_default_str();
  app.add_option("--parts-dir", o->parts_dir, "folder of finished units (default: <out>.parts)");
  app.add_option("--shard", o->shard_text, "build only share i of N (i/N); merge-packs joins the shares");
  app.add_option("--debug-dir", o->debug_dir, "write pictures of a sample of views here");
  app.add_option("--debug-views", o->debug_views, "pictures per model")->capture_default_str();
  app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
}

int ReportBuild(const BuildViewsOptions& o, const BuildViewsSummary& s) {
  if (o.sharded) {
    std::cout << "shard: " << o.shard.index << "/" << o.shard.count << "\nparts: " << o.PartsDir().string() << "\nunits: " << s.units
              << " (rendered now: " << s.units_rendered << ")\n";
  } else {
    std::cout << "pack: " << o.out.string() << "\nmodels: " << s.models << " (left out: " << s.left_out << "), views: " << s.views
              << ", features: " << s.features << "\n";
  }
  PF_LOG_INFO("build-views: {} units ({} rendered now) in {:.1f} s", s.units, s.units_rendered, s.seconds);
  return 0;
}

Command BuildViewsCommand(const std::string& cl) {
  return {"build-views", "render the edge views of every model of a manifest over a pose range into an HDF5 view pack",
          [cl](CLI::App& app) {
            auto o = std::make_shared<BuildViewsOptions>();
            auto query = std::make_shared<FetchOptions>();
            auto select = std::make_shared<SelectModelsOptions>();
            auto morph = std::make_shared<MorphModelsOptions>();
            auto work = std::make_shared<std::filesystem::path>();
            app.add_option("--models", o->models, "manifest.json (fetch-models or morph-models) or its folder");
            app.add_option("--query", query->query, "instead of --models: fetch, select and morph models for this name first");
            app.add_option("--source", query->source, "with --query: a model folder or the address of a search service");
            app.add_option("--count", query->count, "with --query: results to fetch")->capture_default_str();
            app.add_option("--work-dir", *work, "with --query: where the fetched, selected and morphed models go (default: <out>.work)");
            AddBuildViewsFlags(app, o.get());
            return [o, query, select, morph, work, cl] {
              if (!o->shard_text.empty()) {
                o->shard = Shard::Parse(o->shard_text);
                o->sharded = true;
              }
              if (!query->query.empty()) {
                if (!o->models.empty()) throw UsageError("--models and --query: give one of them");
                if (query->source.empty()) throw UsageError("--query needs --source");
                const std::filesystem::path dir = work->empty() ? std::filesystem::path(o->out.string() + ".work") : *work;
                query->out = dir / "fetched";
                const auto f = FetchModels(*query, cl);
                std::cout << "fetched: " << f.fetched << " of " << f.results << "\n";
                if (f.fetched == 0) throw Error(ExitCode::kNothingFound, "--query '" + query->query + "': nothing fetched");
                select->models = query->out;
                select->out = dir / "selection.json";
                const auto s = SelectModels(*select, cl);
                std::cout << "inliers: " << s.inliers << " of " << s.loaded << "\n";
                morph->selection = select->out;
                morph->out = dir / "morphed";
                const auto m = MorphModels(*morph, cl);
                std::cout << "morphs: " << m.morphs << "\n";
                o->models = m.manifest;
              }
              if (o->models.empty()) throw UsageError("give --models (a manifest) or --query with --source");
              return ReportBuild(*o, BuildViews(*o, cl));
            };
          }};
}

Command MergePacksCommand(const std::string&) {
  return {"merge-packs", "join the finished units of sharded build-views runs into one view pack",
          [](CLI::App& app) {
            auto parts = std::make_shared<std::filesystem::path>();
            auto out = std::make_shared<std::filesystem::path>();
            app.add_option("--parts-dir", *parts, "the shards' parts folder (<out>.parts by default)");
            app.add_option("--out", *out, "view pack to write (.h5)")->required();
            return [parts, out] {
              const std::filesystem::path dir = parts->empty() ? std::filesystem::path(out->string() + ".parts") : *parts;
              const auto s = MergePacks(dir, *out);
              std::cout << "pack: " << out->string() << "\nmodels: " << s.models << ", units: " << s.units << ", views: " << s.views
                        << ", features: " << s.features << "\n";
              return 0;
            };
          }};
}

Command PackInfoCommand(const std::string&) {
  return {"pack-info", "print what a view pack holds",
          [](CLI::App& app) {
            auto pack = std::make_shared<std::filesystem::path>();
            app.add_option("pack", *pack, "view pack (.h5)")->required();
            return [pack] {
              std::cout << DescribeViewPack(*pack);
              return 0;
            };
          }};
}

Command VerifyCommand(const std::string&) {
  return {"verify", "check a view pack end to end (format, checksums, poses, hierarchy, features)",
          [](CLI::App& app) {
            auto pack = std::make_shared<std::filesystem::path>();
            app.add_option("pack", *pack, "view pack (.h5)")->required();
            return [pack] {
              std::cout << VerifyViewPack(*pack);
              return 0;
            };
          }};
}

Command RenderScenesCommand(const std::string& cl) {
  return {"render-scenes", "render frames with ground-truth poses in the BOP layout (Embree: textures, lights, shadows, noise)",
          [cl](CLI::App& app) {
            auto o = std::make_shared<RenderScenesOptions>();
            auto size = std::make_shared<std::string>();
            auto scales = std::make_shared<std::vector<double>>();
            app.add_option("--models", o->models, "targets: a manifest, a folder of meshes, or mesh files")->required();
            app.add_option("--out", o->out, "dataset folder (BOP layout)")->required();
            app.add_option("--pose-range", o->pose_range, "pose range file (the one build-views reads); default: a table at 0.5-1.2 m");
            app.add_option("--frames", o->frames, "frames to render")->capture_default_str();
            app.add_option("--seed", o->seed, "random seed (same seed, same frames)")->capture_default_str();
            app.add_flag("--stereo", o->stereo, "also render the right image of a rectified pair");
            app.add_option("--baseline", o->baseline_m, "stereo baseline, metres")->capture_default_str();
            app.add_flag("--grey", o->grey, "grey images instead of colour");
            app.add_option("--size", *size, "image size WxH (default: the pose range camera's; intrinsics are scaled)");
            app.add_option("--clutter", o->clutter, "other objects on the table")->capture_default_str();
            app.add_option("--occlusion", o->occlusion, "an occluder hides up to this share of the target (0: none)")->capture_default_str();
            app.add_option("--scale-range", *scales, "true size / model size, drawn per model: MIN MAX")->expected(2);
            app.add_option("--noise", o->noise, "camera noise, standard deviation (share of full scale)")->capture_default_str();
            app.add_option("--blur", o->blur_px, "Gaussian blur, pixels")->capture_default_str();
            app.add_option("--depth-noise", o->depth_noise, "also depth_sensor/: an RGB-D camera's depth, noise of this times z^2 (m) and pixels by depth edges lost")
                ->capture_default_str();
            app.add_option("--max-offset", o->max_offset, "object's image position: up to this share of the image from the centre")->capture_default_str();
            return [o, size, scales, cl] {
              if (!size->empty()) {
                int w = 0, h = 0;
                char x = 0;
                std::istringstream in(*size);
                if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || w <= 0 || h <= 0) throw UsageError("--size: '" + *size + "' is not WxH");
                o->width = w;
                o->height = h;
              }
              if (!scales->empty()) {
                o->scale_min = (*scales)[0];
                o->scale_max = (*scales)[1];
              }
              const auto s = RenderScenes(*o, cl);
              std::cout << "dataset: " << o->out.string() << "\nframes: " << s.frames << ", models: " << s.models
                        << ", mean visible share of the target: " << s.mean_visible << "\n";
              PF_LOG_INFO("render-scenes: {} frames in {:.1f} s", s.frames, s.seconds);
              return 0;
            };
          }};
}

Command EvalCommand(const std::string&) {
  return {"eval", "score detections (BOP CSV or JSON lines) against a BOP dataset's ground truth",
          [](CLI::App& app) {
            auto o = std::make_shared<EvalOptions>();
            app.add_option("--gt", o->gt, "dataset folder (models/ and a split folder with scenes)")->required();
            app.add_option("--detections", o->detections, "detections: BOP CSV or JSON lines")->required();
            app.add_option("--split", o->split, "split folder (default: the first of test, val, train)");
            app.add_option("--json", o->json, "write the report here");
            app.add_option("--min-visible", o->min_visible, "instances seen less than this share are not targets")->capture_default_str()->check(CLI::Range(0.0, 1.0));
            return [o] {
              std::cout << FormatEvalReport(Evaluate(*o));
              return 0;
            };
          }};
}

Command MakeDatabaseCommand(const std::string& cl) {
  return {"make-database", "write a generated, labelled kitchen model database (catalog, models, truth)",
          [cl](CLI::App& app) {
            auto o = std::make_shared<MakeDatabaseOptions>();
            app.add_option("--out", o->out, "output folder")->required();
            app.add_option("--seed", o->seed, "random seed (same seed, same database)")->capture_default_str();
            app.add_option("--instances-per-class", o->instances_per_class, "true models per object class")
                ->capture_default_str()->check(CLI::Range(4, 500));
            app.add_option("--outliers-per-kind", o->outliers_per_kind, "outlier models per kind and class")
                ->capture_default_str()->check(CLI::Range(0, 100));
            return [o, cl] {
              const auto s = MakeDatabase(*o, cl);
              std::cout << "database: " << o->out.string() << "\nmodels: " << s.models << " (" << s.outliers
                        << " outliers), faces " << s.min_faces << "-" << s.max_faces << ", queries: " << s.queries
                        << "\n";
              PF_LOG_INFO("make-database: {} models in {:.1f} s", s.models, s.seconds);
              return 0;
            };
          }};
}

Command FetchModelsCommand(const std::string& cl) {
  return {"fetch-models", "rank a model source's models for a label and download the first N with a manifest",
          [cl](CLI::App& app) {
            auto o = std::make_shared<FetchOptions>();
            app.add_option("--query", o->query, "the object's name, e.g. \"cooking pot\"")->required();
            app.add_option("--source", o->source, "a model folder, or the http(s) address of a search service")->required();
            app.add_option("--out", o->out, "output folder (manifest.json, models/)")->required();
            app.add_option("--count", o->count, "how many results to take")->capture_default_str()->check(CLI::Range(1, 1000));
            app.add_option("--labels", o->labels, "extra labels file, merged into the shipped one")->check(CLI::ExistingFile);
            app.add_option("--cache-dir", o->cache_dir, "download cache (default: ~/.cache/protofind)");
            app.add_flag("--no-cache", o->no_cache, "do not use a download cache");
            return [o, cl] {
              const auto s = FetchModels(*o, cl);
              std::cout << "manifest: " << s.manifest.string() << "\nresults: " << s.results << ", fetched: " << s.fetched
                        << ", left out: " << s.rejected << "\n";
              PF_LOG_INFO("fetch-models: {} of {} models in {:.1f} s", s.fetched, s.results, s.seconds);
              return s.fetched > 0 ? 0 : int(ExitCode::kNothingFound);
            };
          }};
}

Command ServeModelsCommand(const std::string&) {
  return {"serve-models", "serve a model folder over the search protocol (Sketchfab Data API v3 shape)",
          [](CLI::App& app) {
            auto o = std::make_shared<ModelServerOptions>();
            app.add_option("--root", o->root, "model folder (catalog.json or class folders)")->required();
            app.add_option("--port", o->port, "TCP port; 0 picks a free one")->capture_default_str()->check(CLI::Range(0, 65535));
            app.add_option("--host", o->host, "address to listen on")->capture_default_str();
            app.add_option("--token", o->token, "require this API token (Authorization: Token ...)");
            return [o] {
              // Ctrl-C / SIGTERM are taken by sigwait on this thread, not by a handler, so that
              // stopping the server happens outside signal context.
              sigset_t stop_signals;
              sigemptyset(&stop_signals);
              sigaddset(&stop_signals, SIGINT);
              sigaddset(&stop_signals, SIGTERM);
              pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
              ModelServer server(*o, LabelSet::Default());
              server.Bind();
              std::cout << "listening: http://" << o->host << ":" << server.port() << std::endl;
              std::thread serving([&server] { server.Serve(); });
              int signal_number = 0;
              sigwait(&stop_signals, &signal_number);
              server.Stop();
              serving.join();
              PF_LOG_INFO("serve-models: stopped");
              return 0;
            };
          }};
}

Command SelectModelsCommand(const std::string& cl) {
  return {"select-models", "D2 shape distributions + k-means: keep the largest cluster of fetched models",
          [cl](CLI::App& app) {
            auto o = std::make_shared<SelectModelsOptions>();
            app.add_option("--models", o->models, "manifest.json of fetch-models, or its folder")->required();
            app.add_option("--out", o->out, "selection file to write (JSON)")->required();
            app.add_option("--picture", o->picture, "contact sheet to write (PNG)");
            app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
            AddSelectionFlags(app, &o->selection);
            return [o, cl] {
              const auto s = SelectModels(*o, cl);
              std::cout << "selection: " << o->out.string() << "\nmodels: " << s.loaded << " of " << s.models
                        << " loaded, inliers: " << s.inliers << "\n";
              if (!o->picture.empty()) std::cout << "picture: " << o->picture.string() << "\n";
              PF_LOG_INFO("select-models: {} inliers of {} in {:.2f} s", s.inliers, s.loaded, s.seconds);
              return 0;
            };
          }};
}

Command BenchSelectionCommand(const std::string& cl) {
  return {"bench-selection", "run many queries against a generated database and score the inlier sets",
          [cl](CLI::App& app) {
            auto o = std::make_shared<BenchSelectionOptions>();
            app.add_option("--database", o->database, "folder written by make-database")->required();
            app.add_option("--queries", o->queries, "how many queries")->capture_default_str()->check(CLI::PositiveNumber);
            app.add_option("--count", o->count, "results per query")->capture_default_str();
            app.add_option("--json", o->json, "write the report here");
            app.add_option("--threads", o->threads, "threads (0: all cores)")->capture_default_str();
            AddSelectionFlags(app, &o->selection);
            return [o, cl] {
              BenchSelection(*o, std::cout, cl);
              return 0;
            };
          }};
}

Command MeshInfoCommand(const std::string&) {
  return {"mesh-info", "load a mesh file as every stage does and print what loading did",
          [](CLI::App& app) {
            auto o = std::make_shared<MeshLoadOptions>();
            auto file = std::make_shared<std::string>();
            app.add_option("file", *file, "mesh file")->required();
            app.add_option("--units", o->units, "auto, m, cm, mm, in, ft, or metres per unit")->capture_default_str();
            app.add_option("--up-axis", o->up_axis, "auto, +x, -x, +y, -y, +z, -z")->capture_default_str();
            return [o, file] {
              const LoadedMesh m = LoadMesh(*file, *o);
              const AxisBox box = BoundingBox(m.mesh);
              nlohmann::json j = m.report.ToJson();
              j["size_m"] = {box.size().x(), box.size().y(), box.size().z()};
              j["area_m2"] = SurfaceArea(m.mesh);
              std::cout << JsonText(j, 2) << "\n";
              return 0;
            };
          }};
}

}  // namespace

std::vector<Command> OfflineCommands(const std::string& cl) {
  return {MakeDatabaseCommand(cl), FetchModelsCommand(cl), SelectModelsCommand(cl), AlignModelsCommand(cl),
          MorphModelsCommand(cl), BuildViewsCommand(cl), MergePacksCommand(cl), PackInfoCommand(cl),
          VerifyCommand(cl), RenderScenesCommand(cl), EvalCommand(cl), BenchSelectionCommand(cl), ServeModelsCommand(cl), MeshInfoCommand(cl)};
}

}  // namespace protofind
