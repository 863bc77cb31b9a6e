#pragma once
// render-scenes: camera frames in which the true pose of every object is known, in the BOP
// dataset layout (Hodan et al., "BOP: Benchmark for 6D Object Pose Estimation", ECCV 2018):
//
//   OUT/camera.json                      the camera (BOP)
//   OUT/models/obj_000001.ply ...        each target at its true size, millimetres
//   OUT/models/models_info.json          diameter, extent, symmetries; model_file and model_scale
//                                        (true size / size of the model file: an extension)
//   OUT/test/000001/rgb|gray/000000.png  left images (rgb_right|gray_right with --stereo)
//   OUT/test/000001/depth/000000.png     uint16, depth_mm = value * depth_scale
//   OUT/test/000001/mask_visib/000000_000000.png
//   OUT/test/000001/scene_camera.json    cam_K, depth_scale, cam_R_w2c, cam_t_w2c (+ baseline_mm)
//   OUT/test/000001/scene_gt.json        cam_R_m2c, cam_t_m2c (mm), obj_id
//   OUT/test/000001/scene_gt_info.json   bbox_obj, bbox_visib, px_count_all, px_count_visib, visib_fract
//                                        (+ occlusion_requested)
//   OUT/test/000001/depth_right, mask_visib_right   with --stereo: the right camera's
//   OUT/calibration/camera.yml           OpenCV FileStorage, as calibrateCamera writes it;
//                                        with --stereo intrinsics.yml and extrinsics.yml as
//                                        OpenCV's stereo_calib writes them (rectified pair)
//
// Each frame: one target (round robin over the models) standing on a textured table at a random
// place and turn, the camera at a pose drawn from the pose range (looking past the object so
// that it is not always in the middle), clutter around it, optionally an occluder in front of
// it, three lights with shadows, blur and noise.
#include <filesystem>
#include <string>
#include <vector>

namespace protofind {

struct RenderScenesOptions {
  std::vector<std::string> models;    // a manifest, a folder of meshes, or mesh files
  std::filesystem::path out;
  std::filesystem::path pose_range;   // direct or world form; empty: a table range at 0.5-1.2 m
  int frames = 10;
  std::uint64_t seed = 1;
  bool stereo = false;
  double baseline_m = 0.06;
  bool grey = false;
  int width = 0, height = 0;          // 0: the pose range camera's size (intrinsics scaled otherwise)
  int clutter = 3;                    // other objects on the table
  double occlusion = 0.0;             // an occluder hides up to this share of the target (0: none)
  double scale_min = 0.8, scale_max = 1.25;  // true size / model file size, drawn once per model
  double noise = 0.01;                // camera noise, standard deviation in units of full scale
  double blur_px = 0.6;               // Gaussian blur, standard deviation in pixels
  double max_offset = 0.25;           // the object's image position, up to this share of the image from the centre
  // > 0: also depth_sensor/, the depth as an RGB-D camera gives it: Gaussian noise of this
  // standard deviation times z^2 (metres; 0.003: 1.5 mm at 0.7 m), and half the pixels beside a
  // depth edge (over 2 cm within 3 x 3) lost. depth/ stays exact (eval reads it).
  double depth_noise = 0;
  void Check() const;
};

struct RenderScenesSummary {
  std::size_t frames = 0, models = 0;
  double mean_visible = 0;
  double seconds = 0;
};

RenderScenesSummary RenderScenes(const RenderScenesOptions& options, const std::string& command_line);

}  // namespace protofind
