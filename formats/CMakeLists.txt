# Formats the online side may use (pose ranges now; view packs, calibration, detections next) go
# in protofind_formats; mesh files (assimp) in protofind_formats_mesh, which only the offline
# side links.
add_library(protofind_formats STATIC pose_range_io.cpp view_pack.cpp detections.cpp calibration.cpp)
protofind_target(protofind_formats)
target_link_libraries(protofind_formats PUBLIC protofind_common PRIVATE yaml-cpp hdf5::hdf5 opencv_core)

add_library(protofind_formats_mesh STATIC mesh_io.cpp ply_reader.cpp)
protofind_target(protofind_formats_mesh)
target_link_libraries(protofind_formats_mesh PUBLIC protofind_common PRIVATE assimp::assimp)
