# Tracker: template tracking (SSD, ZNCC, defocus-aware), pose and depth (thesis ch. 7).
# Depth comes from the dfd models: without the dfd core there is no tracker.
if(NOT TARGET semvs_dfd_core)
  message(WARNING "tracker: semvs_dfd_core is not built (SEMVS_SERVICES must list dfd before tracker); skipping the tracker")
  return()
endif()
add_library(semvs_tracker_core STATIC
  core/src/warp.cpp
  core/src/template_tracker.cpp
  core/src/pose.cpp
  core/src/session.cpp)
target_include_directories(semvs_tracker_core PUBLIC core/include)
# find_package(VISP) resets CMAKE_CXX_STANDARD to 17 in the root scope: ask for C++20 explicitly.
target_compile_features(semvs_tracker_core PUBLIC cxx_std_20)
target_link_libraries(semvs_tracker_core
  PUBLIC semvs_common_core semvs_dfd_core Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_tracker_core_tests
    core/tests/warp_test.cpp
    core/tests/template_tracker_test.cpp
    core/tests/pose_test.cpp)
  target_link_libraries(semvs_tracker_core_tests PRIVATE semvs_tracker_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_tracker_core_tests DISCOVERY_MODE PRE_TEST)
endif()

# Simulated runs (imaging simulator) shared by `semvs track` and `semvs bench track`.
if(TARGET semvs_imaging_core)
  add_library(semvs_tracker_sim STATIC tools/sim_run.cpp)
  target_include_directories(semvs_tracker_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semvs_tracker_sim PUBLIC semvs_tracker_core semvs_imaging_core PRIVATE semvs_warnings)

  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_tracker.cpp
                               ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_tracker.cpp)
  target_link_libraries(semvs PRIVATE semvs_tracker_sim opencv_imgcodecs)
  # ViSP 3.5 (GPL) only as the benchmark's peer: compiled into the bench source only.
  # ViSP's headers are not C++20: the peer is a C++17 library with a ViSP-free interface.
  if(VISP_FOUND)
    add_library(semvs_tracker_visp_peer STATIC tools/visp_peer.cpp)
    set_target_properties(semvs_tracker_visp_peer PROPERTIES CXX_STANDARD 17)
    target_include_directories(semvs_tracker_visp_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(semvs_tracker_visp_peer PUBLIC opencv_core PRIVATE ${VISP_LIBRARIES})
    set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_tracker.cpp TARGET_DIRECTORY semvs PROPERTIES
      COMPILE_DEFINITIONS SEMVS_HAVE_VISP)
    target_link_libraries(semvs PRIVATE semvs_tracker_visp_peer)
  endif()

  if(SEMVS_BUILD_TESTS)
    # The benchmark's smoke run parses and has the required keys (not a timing test).
    add_test(NAME tracker_bench_smoke
      COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_bench_json.py $<TARGET_FILE:semvs>)
    set_tests_properties(tracker_bench_smoke PROPERTIES TIMEOUT 300)
    add_test(NAME tracker_cli_bad_input
      COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_cli_bad_input.py $<TARGET_FILE:semvs>)
  endif()
endif()

# DDS adapter semvs-tracker and its service-level tests (docs/adding-a-service.md).
if(TARGET semvs_common_dds AND COMMAND semvs_add_service_executable)
  semvs_add_options_library(tracker SOURCES service/tracker_options.cpp)
  semvs_add_service_executable(tracker SOURCES service/tracker_service.cpp service/tracker_msg.cpp LIBS semvs_tracker_core semvs_tracker_options)
  semvs_add_service_test(semvs_tracker_service_tests SOURCES tests/tracker_service_test.cpp
    LIBS opencv_imgproc DEPENDS semvs-tracker)
endif()
