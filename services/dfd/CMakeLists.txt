# dfd: depth-from-defocus estimator (thesis ch. 4, §7.4.2–7.4.3).
add_library(semvs_dfd_core STATIC
  core/src/sharpness.cpp
  core/src/gradient.cpp
  core/src/fourier_blur.cpp
  core/src/depth.cpp
  core/src/particle_filter.cpp
  core/src/estimator.cpp
  core/src/depth_map.cpp
  core/src/optics.cpp)
target_include_directories(semvs_dfd_core PUBLIC core/include PRIVATE core/src)
# find_package(VISP) in the root resets CMAKE_CXX_STANDARD to 17: the headers use std::span.
target_compile_features(semvs_dfd_core PUBLIC cxx_std_20)
target_link_libraries(semvs_dfd_core
  PUBLIC semvs_common_core opencv_core opencv_imgproc Eigen3::Eigen
  PRIVATE opencv_photo semvs_warnings)
# The fused gradient pass and the spectra loops are the hot paths: let GCC vectorise them.
set_source_files_properties(core/src/gradient.cpp core/src/sharpness.cpp core/src/fourier_blur.cpp
  PROPERTIES COMPILE_OPTIONS "-O3")

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_dfd_core_tests
    core/tests/sharpness_test.cpp
    core/tests/gradient_test.cpp
    core/tests/fourier_blur_test.cpp
    core/tests/depth_test.cpp
    core/tests/particle_filter_test.cpp
    core/tests/depth_map_unit_test.cpp)
  target_link_libraries(semvs_dfd_core_tests PRIVATE semvs_dfd_core semvs_warnings GTest::gtest_main)
  if(TARGET semvs_imaging_core)
    # Jacobians against finite differences on simulator renders.
    target_sources(semvs_dfd_core_tests PRIVATE core/tests/sim_jacobian_test.cpp core/tests/depth_map_sim_test.cpp
      core/tests/optics_sim_test.cpp)
    target_link_libraries(semvs_dfd_core_tests PRIVATE semvs_imaging_core)
  endif()
  gtest_discover_tests(semvs_dfd_core_tests DISCOVERY_MODE PRE_TEST)
endif()

# CLI commands (`semvs focus-curve`, `semvs bench dfd`): they drive the simulator in-process.
if(TARGET semvs_imaging_core)
  target_sources(semvs PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_dfd.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_dfd.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/focus_sweep.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_depth_map.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/depth_map_io.cpp)
  target_include_directories(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semvs PRIVATE semvs_dfd_core semvs_imaging_core opencv_imgcodecs)
  if(SEMVS_BUILD_TESTS)
    add_test(NAME DfdBenchSmoke
      COMMAND python3 -c "import json,subprocess,sys; o=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); d=o['depth_rmse_um']; assert all(k in o for k in ('gradient_jacobian_ms','fourier_sigma_ms','depth_rmse_um','z_servo')), o.keys(); assert all(k in d for k in ('sigma','gradient','particle_filter')); assert all(set(('law','final_error_um','iterations'))<=set(s) for s in o['z_servo']); assert [s['law'] for s in o['z_servo']]==['analytic','rational','fourier']; print('ok')"
              $<TARGET_FILE:semvs> bench dfd --smoke --json)
    add_test(NAME DfdFocusCurveCli
      COMMAND python3 -c "import json,subprocess,sys; o=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); s=o['steps']; assert o['depth_of_field_um']>0 and len(s)==3; assert all(k in s[0] for k in ('defocus_um','G','sigma','functions')); assert len(s[0]['functions'])==10; assert s[1]['G']>s[0]['G']; print('ok')"
              $<TARGET_FILE:semvs> focus-curve --scenario thesis-sem-1000x --z-from-um -120 --z-to-um 0 --step-um 60 --json)
    add_test(NAME DfdFocusCurveBadInput
      COMMAND $<TARGET_FILE:semvs> focus-curve --scenario thesis-sem-1000x --z-from-um 0 --z-to-um -10 --step-um 1)
    set_tests_properties(DfdFocusCurveBadInput PROPERTIES WILL_FAIL TRUE)
    # The figure of docs/depth-map.md: rmse_um <= 1.0 on the 9.4 um relief, coverage >= 0.9.
    add_test(NAME DfdDepthMapCli
      COMMAND python3 -c "import json,subprocess,sys; o=json.loads(subprocess.run(sys.argv[1:],check=True,capture_output=True,text=True).stdout); assert all(k in o for k in ('rmse_um','coverage','sweep_frames','ms')), o.keys(); assert o['sweep_frames']==41 and o['rmse_um']<=1.0 and o['coverage']>=0.9 and o['relief_true_um']>9, o; print('ok', o['rmse_um'], o['coverage'])"
              $<TARGET_FILE:semvs> depth-map --scenario thesis-sem-1000x --json)
    add_test(NAME DfdDepthMapBadInput COMMAND $<TARGET_FILE:semvs> depth-map --scenario thesis-sem-1000x --step-um 0)
    add_test(NAME DfdDepthMapTexturelessRefused COMMAND $<TARGET_FILE:semvs> depth-map --scenario textureless --json)
    set_tests_properties(DfdDepthMapBadInput DfdDepthMapTexturelessRefused PROPERTIES WILL_FAIL TRUE)
  endif()
endif()

# The service's option table (docs/dfd.md; tests/options), DDS-free.
semvs_add_options_library(dfd SOURCES service/dfd_options.cpp LIBS semvs_dfd_core)

# DDS adapter semvs-dfd and its service-level tests (docs/adding-a-service.md).
if(TARGET semvs_common_dds AND COMMAND semvs_add_service_executable)
  semvs_add_service_executable(dfd SOURCES service/dfd_service.cpp service/dfd_msg.cpp service/sweep_io.cpp
    service/depth_map_request.cpp tools/depth_map_io.cpp
    LIBS semvs_dfd_options opencv_imgcodecs)
  target_include_directories(semvs-dfd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  semvs_add_service_test(semvs_dfd_service_tests SOURCES tests/dfd_service_test.cpp
    LIBS opencv_imgproc opencv_imgcodecs semvs_imaging_core DEPENDS semvs-dfd semvs-stage semvs-imaging semvs-servo)
  # SweepIo on its own, against a real semvs-stage.
  semvs_add_service_test(semvs_dfd_sweep_io_tests SOURCES tests/sweep_io_test.cpp service/sweep_io.cpp
    LIBS semvs_dfd_options DEPENDS semvs-stage)
  target_include_directories(semvs_dfd_sweep_io_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/service)
endif()

# Issue 15: no service but imaging is given a scenario's optics (deploy/*.yaml,
# the demo's launch arguments).
if(SEMVS_BUILD_TESTS)
  add_test(NAME DfdNoGivenOptics
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/no_given_optics_test.py ${SEMVS_SOURCE_ROOT})
  set_tests_properties(DfdNoGivenOptics PROPERTIES LABELS "optics")
endif()
