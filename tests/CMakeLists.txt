include(GoogleTest)

# One test binary per layer; each test case becomes its own ctest entry.
function(protofind_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  protofind_target(${name})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PROTOFIND_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    PROTOFIND_BIN="$<TARGET_FILE:protofind>"
    PROTOFIND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

protofind_test(test_common SOURCES common/hash_test.cpp common/files_test.cpp common/mesh_test.cpp
  LIBS protofind_common)
protofind_test(test_formats SOURCES formats/mesh_io_test.cpp formats/pose_range_test.cpp formats/view_pack_test.cpp
  LIBS protofind_formats protofind_formats_mesh hdf5::hdf5)
protofind_test(test_offline SOURCES offline/labels_test.cpp offline/d2_test.cpp offline/kmeans_test.cpp
  offline/database_test.cpp offline/http_test.cpp offline/cli_test.cpp offline/align_test.cpp offline/view_sampling_test.cpp offline/edge_views_test.cpp offline/build_views_test.cpp offline/render_scenes_test.cpp offline/eval_test.cpp
  LIBS protofind_offline PkgConfig::HTTPLIB ssl crypto)
add_dependencies(test_offline protofind)
protofind_test(test_online SOURCES online/gradient_pyramid_test.cpp online/shape_search_test.cpp online/view_index_test.cpp online/match_online_test.cpp online/stereo_calibration_test.cpp online/hypotheses_test.cpp online/frame_source_test.cpp online/undistorter_test.cpp online/stereo_scale_test.cpp online/free_space_test.cpp
  LIBS protofind_online protofind_offline)
target_compile_definitions(test_online PRIVATE MATCH_ONLINE_BIN="$<TARGET_FILE:match_online>" CALIBRATE_STEREO_BIN="$<TARGET_FILE:calibrate_stereo>")
add_dependencies(test_online match_online calibrate_stereo protofind)

# The sharded build on a real one-node Slurm cluster (installs slurm-wlm and munge when missing;
# skipped unless root on Debian).
add_test(NAME Slurm.ShardedBuildOnARealCluster COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/slurm/test_on_slurm.sh $<TARGET_FILE:protofind>)
set_tests_properties(Slurm.ShardedBuildOnARealCluster PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
