# Formats the online side may use (view packs, calibration, detections) go in protofind_formats;
# mesh files (assimp) in protofind_formats_mesh, which only the offline side links.
add_library(protofind_formats_mesh STATIC mesh_io.cpp)
protofind_target(protofind_formats_mesh)
target_link_libraries(protofind_formats_mesh PUBLIC protofind_common PRIVATE assimp::assimp)
