# Tracker: template tracking (SSD, ZNCC, defocus-aware), pose and depth (thesis ch. 7).
add_library(semvs_tracker_core STATIC
  core/src/warp.cpp
  core/src/template_tracker.cpp)
target_include_directories(semvs_tracker_core PUBLIC core/include)
target_link_libraries(semvs_tracker_core
  PUBLIC semvs_common_core Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_tracker_core_tests
    core/tests/warp_test.cpp
    core/tests/template_tracker_test.cpp)
  target_link_libraries(semvs_tracker_core_tests PRIVATE semvs_tracker_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_tracker_core_tests DISCOVERY_MODE PRE_TEST)
endif()
