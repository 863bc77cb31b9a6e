#pragma once
// eval: scores a detection file against a BOP dataset's ground truth (render-scenes writes one;
// a user's real BOP dataset in the same layout reads the same).
//
// Targets are the ground-truth instances seen at least 10% (visib_fract, when scene_gt_info.json
// is there). Per image and object, detections are taken by falling score and each is matched to
// the unmatched instance it fits best (smallest MSSD). Recall at a threshold: the share of
// targets whose match is within it; precision: the share of detections that are. Reported:
// AR_MSSD (thresholds 0.05..0.5 of the diameter) and AR_MSPD (5..50 px at 640 px width), as in
// BOP 2019; recall and precision at ADD(-S) < 10% of the diameter; mean ADD and ADD-S; rotation
// and translation errors (median, 90th percentile); scale error when detections carry a scale;
// false positives per frame; recall at MSPD <= 10 px (at 640 px width) over all targets, the
// unoccluded ones (seen >= 95%), those 5-25% hidden and those hidden more, with the detections
// off by more than that per 100 frames; mean time per frame. With the scenes' depth images
// (depth/, depth_scale in scene_camera.json): VSD of each target's match (delta 15 mm), AR_VSD
// (tau 0.05..0.5 of the diameter, thresholds 0.05..0.5) and recall at VSD < 0.3 with tau 20 mm
// by the same visibility bins, with the detections off by more per 100 frames.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace protofind {

struct EvalOptions {
  std::filesystem::path gt;          // dataset root (models/, and a split folder)
  std::string split;                 // empty: the first of test, val, train that exists
  std::filesystem::path detections;  // BOP CSV or JSON lines
  std::filesystem::path json;        // optional report
  double min_visible = 0.1;
};

// The report (also printed by the command). InputError naming file and line on bad input.
nlohmann::json Evaluate(const EvalOptions& options);
std::string FormatEvalReport(const nlohmann::json& report);

}  // namespace protofind
