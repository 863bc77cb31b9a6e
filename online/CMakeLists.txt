# The robot side. It links the common layer, OpenCV and TBB only: no assimp, no Embree, so that
# the matcher stays small and a violation fails to link.
add_library(protofind_online STATIC search/gradient_pyramid.cpp search/shape_search.cpp refine/pose_refinement.cpp stereo/stereo_scale.cpp)
protofind_target(protofind_online)
target_link_libraries(protofind_online PUBLIC protofind_formats protofind_common opencv_core opencv_imgproc opencv_calib3d TBB::tbb)

add_executable(match_online match_online_main.cpp)
set_target_properties(match_online PROPERTIES OUTPUT_NAME match-online)
protofind_target(match_online)
target_link_libraries(match_online PRIVATE protofind_online opencv_imgcodecs opencv_videoio)
