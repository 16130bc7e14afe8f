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
  core/src/image_views.cpp
  core/src/json.cpp
  core/src/hand_eye.cpp
  core/src/registration.cpp
  core/src/hand_eye_json.cpp)
target_include_directories(semvs_calibration_core PUBLIC core/include)
target_link_libraries(semvs_calibration_core
  PUBLIC semvs_common_core Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs
         opencv_video nlohmann_json::nlohmann_json
  PRIVATE semvs_warnings)

# Views rendered by the embedded simulator (links the imaging core; the
# calibration core above stays independent of the simulator it is tested on).
if(TARGET semvs_imaging_core)
  add_library(semvs_calibration_sim STATIC core/src/sim_capture.cpp core/src/sim_hand_eye.cpp)
  target_link_libraries(semvs_calibration_sim PUBLIC semvs_calibration_core semvs_imaging_core PRIVATE semvs_warnings)
  if(SEMVS_BUILD_TESTS)
    add_executable(semvs_calibration_sim_tests core/tests/sim_calibration_test.cpp)
    target_link_libraries(semvs_calibration_sim_tests PRIVATE semvs_calibration_sim semvs_warnings GTest::gtest_main)
    gtest_discover_tests(semvs_calibration_sim_tests DISCOVERY_MODE PRE_TEST)
  endif()
endif()

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_calibration_core_tests
    core/tests/model_test.cpp
    core/tests/calibrate_test.cpp
    core/tests/detect_test.cpp
    core/tests/sweep_test.cpp
    core/tests/rig_test.cpp
    core/tests/hand_eye_test.cpp)
  target_link_libraries(semvs_calibration_core_tests PRIVATE semvs_calibration_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_calibration_core_tests DISCOVERY_MODE PRE_TEST)
endif()

# CLI: `semvs calibrate` and `semvs bench calibration` (need the simulator).
if(TARGET semvs_calibration_sim)
  target_sources(semvs PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_calibration.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/run_scenario.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_calibration.cpp)
  target_include_directories(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
  target_link_libraries(semvs PRIVATE semvs_calibration_sim nlohmann_json::nlohmann_json)
endif()

# Hand-eye on the simulator, and the servo with the nominal vs the calibrated
# camera_T_stage: `semvs hand-eye` and the hand-eye section of the benchmark.
if(TARGET semvs_calibration_sim AND TARGET semvs_servo_sim)
  add_library(semvs_calibration_hand_eye_run STATIC tools/run_hand_eye.cpp)
  target_include_directories(semvs_calibration_hand_eye_run PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
  target_link_libraries(semvs_calibration_hand_eye_run PUBLIC semvs_calibration_sim semvs_servo_sim
                        nlohmann_json::nlohmann_json PRIVATE semvs_warnings)
  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_hand_eye.cpp)
  target_link_libraries(semvs PRIVATE semvs_calibration_hand_eye_run)
  target_compile_definitions(semvs PRIVATE SEMVS_HAVE_HAND_EYE_RUN=1)
  if(SEMVS_BUILD_TESTS)
    add_executable(semvs_calibration_hand_eye_sim_tests core/tests/sim_hand_eye_test.cpp)
    target_link_libraries(semvs_calibration_hand_eye_sim_tests PRIVATE semvs_calibration_hand_eye_run semvs_warnings
                          GTest::gtest_main)
    gtest_discover_tests(semvs_calibration_hand_eye_sim_tests DISCOVERY_MODE PRE_TEST
                         PROPERTIES LABELS hand_eye TIMEOUT 600)
    add_test(NAME CalibrationHandEyeCliJson
      COMMAND python3 -c "import json,subprocess,sys; j=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); assert j['handeye_rotation_error_deg']<0.1, j['handeye_rotation_error_deg']; assert j['handeye_scale_error']<0.01, j['handeye_scale_error']; assert abs(j['truth']['scale_vs_nominal'])>0.029 and j['truth']['error_vs_nominal']['angle_deg']>=2, j['truth']; assert j['uses_truth']==[]; [j['hand_eye'][k] for k in ('camera_R_stage','px_per_um','rotation_sigma_deg','covariance')]"
              $<TARGET_FILE:semvs> hand-eye --scenario handeye-sem-1000x --json)
    add_test(NAME CalibrationHandEyeCliNoTexture COMMAND $<TARGET_FILE:semvs> hand-eye --scenario textureless)
    set_tests_properties(CalibrationHandEyeCliNoTexture PROPERTIES WILL_FAIL TRUE)
    set_tests_properties(CalibrationHandEyeCliJson CalibrationHandEyeCliNoTexture PROPERTIES LABELS hand_eye)
  endif()
endif()

if(SEMVS_BUILD_TESTS AND TARGET semvs_calibration_sim)
  # The benchmark's smoke run prints parseable JSON with the issue's figures.
  add_test(NAME CalibrationBenchSmoke
    COMMAND python3 -c "import json,subprocess,sys; j=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); [j[k] for k in ('sweep','noise','distortion_none_simulated','distortion_recovered','perspective_ambiguity','real_images')]; s=j['sweep']; assert s['points'] and 'kx' in s['k'] and 'worst_p_err_rel' in s, s; r=j['real_images']; assert (not r['available']) or ('rms_px' in r['ours'] and 'rms_px' in r['opencv']), r; h=j.get('hand_eye'); assert h is None or (h['handeye_rotation_error_deg']<0.1 and h['handeye_scale_error']<0.01 and len(h['runs'])==2), h"
            $<TARGET_FILE:semvs> bench calibration --smoke --json)
  set_tests_properties(CalibrationBenchSmoke PROPERTIES TIMEOUT 300)
  # CLI: JSON keys on a scenario; bad input -> message and non-zero exit.
  add_test(NAME CalibrationCliScenarioJson
    COMMAND python3 -c "import json,subprocess,sys; j=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); [j[k] for k in ('model','px','py','rms_px','views','solve_ms','truth','magnification')]; assert all('rms_px' in v for v in j['views']); assert 'u0' not in j; assert abs(j['px_err_rel'])<1e-3, j['px_err_rel']"
            $<TARGET_FILE:semvs> calibrate --scenario calibration-rig --model parallel --views 4 --json)
  add_test(NAME CalibrationCliBadPattern
    COMMAND $<TARGET_FILE:semvs> calibrate --images /nonexistent --pattern chessboard:9x7 --model parallel)
  set_tests_properties(CalibrationCliBadPattern PROPERTIES WILL_FAIL TRUE)
  add_test(NAME CalibrationCliNoRig
    COMMAND $<TARGET_FILE:semvs> calibrate --scenario textureless --model parallel)
  set_tests_properties(CalibrationCliNoRig PROPERTIES WILL_FAIL TRUE)
  add_test(NAME CalibrationCliPatternNotFound
    COMMAND $<TARGET_FILE:semvs> calibrate --images ${CMAKE_CURRENT_SOURCE_DIR}/core/tests/data/blank --pattern chessboard:9x7:10)
  set_tests_properties(CalibrationCliPatternNotFound PROPERTIES WILL_FAIL TRUE)
endif()

# The service's option table (docs/calibration.md; tests/options), DDS-free.
semvs_add_options_library(calibration SOURCES service/calibration_options.cpp LIBS semvs_calibration_core)

# The DDS adapter semvs-calibration and its service-level tests.
if(TARGET semvs_common_dds AND TARGET semvs_calibration_sim)
  semvs_add_service_executable(calibration SOURCES service/calibration_service.cpp service/calibration_msg.cpp
    service/topics_capture.cpp service/result_store.cpp service/calibration_job.cpp
    LIBS semvs_calibration_sim semvs_calibration_options)
  semvs_add_service_test(semvs_calibration_service_tests SOURCES tests/calibration_service_test.cpp
    DEPENDS semvs-calibration)
  if(TARGET semvs_calibration_service_tests)
    target_compile_definitions(semvs_calibration_service_tests PRIVATE
      SEMVS_CALIBRATION_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/core/tests/data")
  endif()
  # Hand-eye through DDS: calibration publishes, the servo uses it.
  if(TARGET semvs-servo)
    semvs_add_service_test(semvs_calibration_hand_eye_service_tests SOURCES tests/hand_eye_service_test.cpp
      LIBS opencv_imgproc DEPENDS semvs-calibration semvs-servo)
  endif()
endif()
