# Calibration (thesis ch. 2): DDS-free core, CLI commands, and (once the DDS
# layer exists) the semvs-calibration service adapter.
add_library(semvs_calibration_core STATIC
  core/src/model.cpp
  core/src/pattern.cpp
  core/src/detect.cpp
  core/src/init.cpp
  core/src/calibrate.cpp
  core/src/sweep.cpp
  core/src/synthetic.cpp
  core/src/rig.cpp
  core/src/json.cpp)
target_include_directories(semvs_calibration_core PUBLIC core/include)
target_link_libraries(semvs_calibration_core
  PUBLIC semvs_common_core Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc opencv_calib3d
         nlohmann_json::nlohmann_json
  PRIVATE semvs_warnings)

# Views rendered by the embedded simulator (links the imaging core; the
# calibration core above stays independent of the simulator it is tested on).
if(TARGET semvs_imaging_core)
  add_library(semvs_calibration_sim STATIC core/src/sim_capture.cpp)
  target_link_libraries(semvs_calibration_sim PUBLIC semvs_calibration_core semvs_imaging_core PRIVATE semvs_warnings)
endif()

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_calibration_core_tests
    core/tests/model_test.cpp
    core/tests/calibrate_test.cpp
    core/tests/detect_test.cpp
    core/tests/sweep_test.cpp)
  target_link_libraries(semvs_calibration_core_tests PRIVATE semvs_calibration_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_calibration_core_tests DISCOVERY_MODE PRE_TEST)
endif()
