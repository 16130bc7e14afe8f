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
