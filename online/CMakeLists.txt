# The robot side. It links the common layer, OpenCV and TBB only: no assimp, no Embree, so that
# the matcher stays small and a violation fails to link.
add_library(protofind_online STATIC search/gradient_pyramid.cpp search/shape_search.cpp search/view_index.cpp refine/pose_refinement.cpp refine/match_refinement.cpp refine/free_space.cpp stereo/stereo_scale.cpp
  stereo/rectifier.cpp stereo/stereo_calibrate.cpp io/frame_source.cpp io/undistorter.cpp belief/hypotheses.cpp)
protofind_target(protofind_online)
# The matcher's loops: no code here reads errno or floating-point exception flags, and without
# them sqrt, divisions and compares vectorise.
target_compile_options(protofind_online PRIVATE -fno-math-errno -fno-trapping-math)
# ScoreAt's AVX2 and plain paths give the same sums to the bit only if no multiply-add is fused.
set_source_files_properties(search/shape_search.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_link_libraries(protofind_online PUBLIC protofind_formats protofind_common opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_videoio TBB::tbb)

add_executable(match_online match_online_main.cpp)
set_target_properties(match_online PROPERTIES OUTPUT_NAME match-online)
protofind_target(match_online)
target_link_libraries(match_online PRIVATE protofind_online)

add_executable(calibrate_stereo calibrate_stereo_main.cpp)
set_target_properties(calibrate_stereo PROPERTIES OUTPUT_NAME calibrate-stereo)
protofind_target(calibrate_stereo)
target_link_libraries(calibrate_stereo PRIVATE protofind_online)

# Benchmark beside OpenCV's LINE-2D (cv::linemod from opencv_contrib's rgbd module).
add_executable(bench_match search/match_bench.cpp)
protofind_target(bench_match)
target_link_libraries(bench_match PRIVATE protofind_online opencv_rgbd)
