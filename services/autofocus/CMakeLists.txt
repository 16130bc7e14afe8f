# Autofocus (thesis ch. 6): DDS-free core, CLI commands, benchmark, service.
add_library(semvs_autofocus_core STATIC
  core/src/focus_measures.cpp core/src/device_model.cpp core/src/autofocus.cpp
  core/src/sharpness.cpp core/src/optics_sweep.cpp)
target_include_directories(semvs_autofocus_core PUBLIC core/include)
# find_package(VISP) resets CMAKE_CXX_STANDARD to 17 in the root scope: ask for C++20.
target_compile_features(semvs_autofocus_core PUBLIC cxx_std_20)
target_link_libraries(semvs_autofocus_core
  PUBLIC semvs_common_core opencv_core opencv_imgproc Eigen3::Eigen
  PRIVATE semvs_warnings)
# The dfd core's named sharpness functions, when that core is built.
option(SEMVS_AUTOFOCUS_USE_DFD "Autofocus offers the dfd core's sharpness functions" ON)
if(SEMVS_AUTOFOCUS_USE_DFD AND TARGET semvs_dfd_core)
  target_link_libraries(semvs_autofocus_core PRIVATE semvs_dfd_core)
  target_compile_definitions(semvs_autofocus_core PRIVATE SEMVS_AUTOFOCUS_WITH_DFD)
endif()

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_autofocus_core_tests
    core/tests/focus_measures_test.cpp core/tests/device_model_test.cpp
    core/tests/autofocus_test.cpp)
  target_include_directories(semvs_autofocus_core_tests PRIVATE core/tests)
  target_link_libraries(semvs_autofocus_core_tests PRIVATE semvs_autofocus_core semvs_warnings
    GTest::gtest_main)
  gtest_discover_tests(semvs_autofocus_core_tests DISCOVERY_MODE PRE_TEST)
endif()

# Benchmark (needs the simulator).
if(TARGET semvs_imaging_core)
  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_autofocus.cpp)
  target_link_libraries(semvs PRIVATE semvs_autofocus_core semvs_imaging_core)
  if(SEMVS_BUILD_TESTS)
    add_test(NAME AutofocusBenchSmoke
      COMMAND sh -c "$<TARGET_FILE:semvs> bench autofocus --smoke --json | python3 -c \"import json,sys; d=json.load(sys.stdin); m=d['methods']; assert len(m)>=4; [[x[k] for k in ('name','images_mean','time_s_mean','error_um_mean','error_dof_mean','success_rate')] for x in m]; print('ok', [x['name'] for x in m])\"")
  endif()
endif()

# DDS adapter semvs-autofocus, the `semvs autofocus` CLI and the service-level
# tests (docs/adding-a-service.md).
if(TARGET semvs_common_dds)
  semvs_add_options_library(autofocus SOURCES service/autofocus_options.cpp)
  semvs_add_service_executable(autofocus SOURCES service/autofocus_service.cpp
                               LIBS semvs_autofocus_core semvs_autofocus_options)
  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_autofocus.cpp)
  target_link_libraries(semvs PRIVATE semvs_autofocus_core semvs_common_dds)
  if(TARGET semvs_imaging_core)
    semvs_add_service_test(semvs_autofocus_service_tests SOURCES tests/autofocus_service_test.cpp
      LIBS semvs_imaging_core DEPENDS semvs-autofocus)
  endif()
  if(TARGET semvs-imaging)
    semvs_add_service_test(semvs_autofocus_imaging_tests SOURCES tests/autofocus_imaging_test.cpp
      DEPENDS semvs-autofocus semvs-imaging)
  endif()
endif()
