cmake_minimum_required(VERSION 3.20)
project(protofind VERSION 0.1.0 LANGUAGES C CXX)

# Release unless told otherwise: the offline stages and the matcher are useless slow.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(PROTOFIND_BUILD_TESTS "Build the test suite" ON)
option(PROTOFIND_BUILD_BENCHMARKS "Build the benchmarks" ON)

# ---- every dependency, in one place -------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(TBB REQUIRED)
find_package(assimp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(embree 3 REQUIRED)
find_package(cereal REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
if(PROTOFIND_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(PROTOFIND_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

set(PROTOFIND_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wconversion-null)

function(protofind_target target)
  target_compile_options(${target} PRIVATE ${PROTOFIND_WARNINGS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
endfunction()

configure_file(common/version.h.in ${PROJECT_BINARY_DIR}/generated/common/version.h @ONLY)

# The shipped data files (label hierarchy) live beside the code and are copied next to the build.
file(COPY offline/sources/labels.json DESTINATION ${PROJECT_BINARY_DIR}/share/protofind)

add_subdirectory(common)
add_subdirectory(formats)
add_subdirectory(offline)
add_subdirectory(online)

if(PROTOFIND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
