# `semvs bench real` (issue 22): the estimators on real image data from Debian
# packages (visp-images-data, opencv-doc). Needs every core it measures.
if(NOT (TARGET semvs_dfd_core AND TARGET semvs_tracker_core AND TARGET semvs_calibration_core
        AND TARGET semvs_servo_sim AND TARGET semvs_supervisor_sim AND TARGET semvs_autofocus_core))
  message(STATUS "bench real: a core it measures is not built; skipping")
  return()
endif()
add_library(semvs_bench_real STATIC blur_cases.cpp tracking_cases.cpp calibration_cases.cpp loop_cases.cpp)
target_include_directories(semvs_bench_real PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(semvs_bench_real PUBLIC cxx_std_20)
target_link_libraries(semvs_bench_real
  PUBLIC semvs_dfd_core semvs_tracker_core semvs_calibration_core semvs_servo_sim semvs_supervisor_sim
         semvs_autofocus_core semvs_imaging_core nlohmann_json::nlohmann_json opencv_video opencv_calib3d
  PRIVATE semvs_warnings)
# tracking[]'s second peer, ViSP's template tracker (GPL, C++17 headers): a
# C++17 library with a ViSP-free interface, only when ViSP is found.
if(VISP_FOUND)
  add_library(semvs_bench_real_visp STATIC visp_tracking_peer.cpp)
  set_target_properties(semvs_bench_real_visp PROPERTIES CXX_STANDARD 17)
  target_include_directories(semvs_bench_real_visp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semvs_bench_real_visp PUBLIC opencv_core PRIVATE ${VISP_LIBRARIES} semvs_warnings)
  target_link_libraries(semvs_bench_real PRIVATE semvs_bench_real_visp)
  set_source_files_properties(tracking_cases.cpp PROPERTIES COMPILE_DEFINITIONS SEMVS_HAVE_VISP)
endif()
target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli_bench_real.cpp)
target_link_libraries(semvs PRIVATE semvs_bench_real)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_bench_real_tests tests/real_data_test.cpp tests/real_tracking_test.cpp)
  target_link_libraries(semvs_bench_real_tests PRIVATE semvs_bench_real semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_bench_real_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS real)
  add_test(NAME BenchRealSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench real --smoke --json | python3 -c \"import json,sys; j=json.load(sys.stdin); b=j['blur'][0]; t=j['tracking'][0]; c=j['calibration'][0]; l=j['loops']; assert b['noise_max_rel_err'] < 0.2 and b['sigma_max_abs_err_px'] < 0.25, b; assert t['frames_tracked'] == t['frames_total'] and t['agreement_median_px'] <= 3, t; assert c['fx_rel_diff_same_detections'] < 0.01 and c['fy_rel_diff_same_detections'] < 0.01, c; assert len(l) == 3 and all('converged' in x for x in l), l\"")
  set_tests_properties(BenchRealSmoke PROPERTIES TIMEOUT 600 LABELS real ENVIRONMENT SEMVS_ROOT=${SEMVS_SOURCE_ROOT})
endif()
