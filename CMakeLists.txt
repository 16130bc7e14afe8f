cmake_minimum_required(VERSION 3.25)
project(semvs VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the simulator and the servo loop are numeric hot paths.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(SEMVS_BUILD_TESTS "Build unit and service-level tests" ON)
option(SEMVS_BUILD_VISP_PEER "Build the ViSP comparison benchmarks" ON)
# `./semvs test --sanitize`: AddressSanitizer + UndefinedBehaviorSanitizer in
# their own build dir (build-asan); any report fails the test that caused it.
option(SEMVS_SANITIZE "Build with ASan + UBSan" OFF)
if(SEMVS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d photo)
find_package(Ceres REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
if(SEMVS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
find_package(benchmark QUIET)
if(SEMVS_BUILD_VISP_PEER)
  find_package(VISP QUIET)
endif()

# Warnings for our own code only (generated DDS code is compiled without them).
add_library(semvs_warnings INTERFACE)
target_compile_options(semvs_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)

set(SEMVS_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR})
# Runtime data (QoS XML, scenarios, deployment) is read from the source tree.
# Only the two files that need the path get it as a define (SourceRoot() in
# common/core, the test harness), so every other object is independent of the
# checkout's location and ccache shares them between checkouts (base_dir).

include(cmake/semvs.cmake)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(tools/cli)   # defines the `semvs` binary; services add commands to it
if(SEMVS_BUILD_TESTS)
  add_subdirectory(tests/harness)  # before services: their service tests link it
endif()
add_subdirectory(services)
add_subdirectory(tools/selftest)  # `semvs selftest`
add_subdirectory(tools/bench_real)  # `semvs bench real` (needs the service cores)
add_subdirectory(tools/bench_faults)  # `semvs bench faults`, `semvs bench soak` (issue 19)
if(SEMVS_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# Every *_core library stays DDS-free: the configure fails otherwise.
include(cmake/check_core_deps.cmake)
semvs_check_cores_are_dds_free()
