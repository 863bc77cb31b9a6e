add_library(protofind_offline STATIC
  sources/labels.cpp sources/folder_source.cpp sources/http_source.cpp sources/model_server.cpp sources/fetch.cpp
  database/shapes.cpp database/kitchen.cpp database/make_database.cpp
  align/kdtree.cpp align/cube_rotations.cpp align/alignment.cpp align/recovery.cpp align/morph.cpp align/orientation.cpp align/surface_distance.cpp align/morph_models.cpp
  select/d2.cpp select/histogram_distance.cpp select/kmeans.cpp select/selection.cpp select/bench_selection.cpp
  views/view_sampling.cpp views/edge_views.cpp views/build_views.cpp views/debug_views.cpp
  scenes/scene_renderer.cpp scenes/render_scenes.cpp eval/pose_metrics.cpp eval/vsd.cpp eval/evaluate.cpp
  render/thumbnail.cpp render/contact_sheet.cpp render/embree_scene.cpp
  commands.cpp)
protofind_target(protofind_offline)
target_link_libraries(protofind_offline
  PUBLIC protofind_formats protofind_formats_mesh protofind_common ${OpenCV_LIBS} TBB::tbb
  PRIVATE PkgConfig::HTTPLIB ssl crypto embree)

add_executable(protofind protofind_main.cpp)
protofind_target(protofind)
target_link_libraries(protofind PRIVATE protofind_offline)

if(PROTOFIND_BUILD_BENCHMARKS)
  add_executable(bench_d2 select/d2_bench.cpp)
  protofind_target(bench_d2)
  target_link_libraries(bench_d2 PRIVATE protofind_offline benchmark::benchmark)
endif()

if(PROTOFIND_BUILD_BENCHMARKS)
  add_executable(bench_align align/align_bench.cpp)
  protofind_target(bench_align)
  target_link_libraries(bench_align PRIVATE protofind_offline)
  # Open3D is only for the side-by-side timing; scripts/bench.sh installs it.
  find_package(Open3D QUIET)
  if(Open3D_FOUND)
    target_link_libraries(bench_align PRIVATE Open3D::Open3D)
    target_compile_definitions(bench_align PRIVATE PROTOFIND_HAVE_OPEN3D)
  endif()
endif()

if(PROTOFIND_BUILD_BENCHMARKS)
  add_executable(bench_views views/views_bench.cpp)
  protofind_target(bench_views)
  target_link_libraries(bench_views PRIVATE protofind_offline)
  target_compile_definitions(bench_views PRIVATE PROTOFIND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
