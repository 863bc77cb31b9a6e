add_library(protofind_common STATIC
  camera.cpp cli.cpp files.cpp hash.cpp json_file.cpp log.cpp mesh.cpp progress.cpp sampling.cpp stop_signals.cpp threading.cpp)
protofind_target(protofind_common)
target_link_libraries(protofind_common PUBLIC Eigen3::Eigen CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json TBB::tbb Threads::Threads)
