# Imaging: the embedded SEM simulator (DDS-free core), CLI commands, and the
# semvs-imaging service adapter.
add_library(semvs_imaging_core STATIC
  core/src/sim.cpp core/src/samples.cpp core/src/scenario.cpp core/src/column_control.cpp)
target_include_directories(semvs_imaging_core PUBLIC core/include)
target_link_libraries(semvs_imaging_core
  PUBLIC semvs_common_core opencv_core opencv_imgproc
  PRIVATE opencv_imgcodecs semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_imaging_core_tests core/tests/sim_test.cpp core/tests/rig_test.cpp)
  target_link_libraries(semvs_imaging_core_tests PRIVATE semvs_imaging_core opencv_calib3d semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_imaging_core_tests DISCOVERY_MODE PRE_TEST)
endif()

target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_imaging.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_imaging.cpp)
target_link_libraries(semvs PRIVATE semvs_imaging_core opencv_imgcodecs)

if(SEMVS_BUILD_TESTS)
  add_test(NAME SimBenchRenderSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench render --smoke --json | python3 -c \"import json,sys; d=json.load(sys.stdin); r=d['results']; assert len(r)==2 and all(k in x for x in r for k in ('width','height','ms_per_frame')), d\"")
endif()

# DDS adapter semvs-imaging, `semvs imaging` CLI and service-level tests.
add_library(semvs_imaging_msg STATIC service/imaging_msg.cpp)
target_include_directories(semvs_imaging_msg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semvs_imaging_msg PUBLIC semvs_imaging_core semvs_common_dds
  PRIVATE nlohmann_json::nlohmann_json semvs_warnings)
semvs_add_service_executable(imaging SOURCES service/imaging_service.cpp LIBS semvs_imaging_msg)
target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_imaging_service.cpp)
target_link_libraries(semvs PRIVATE semvs_imaging_msg semvs_common_dds)
semvs_add_service_test(semvs_imaging_service_tests SOURCES tests/imaging_service_test.cpp
  LIBS opencv_core DEPENDS semvs-imaging)

# Backend files (recorded images + sidecar) of semvs-imaging: DDS-free
# (files/), tested on real images Debian ships (visp-images-data, opencv-doc).
add_library(semvs_imaging_files STATIC files/src/recording.cpp)
target_include_directories(semvs_imaging_files PUBLIC files/include)
target_link_libraries(semvs_imaging_files PUBLIC semvs_common_core opencv_core yaml-cpp
  PRIVATE opencv_imgcodecs opencv_imgproc semvs_warnings)
semvs_add_options_library(imaging SOURCES service/imaging_options.cpp LIBS semvs_imaging_files)
target_link_libraries(semvs-imaging PRIVATE semvs_imaging_files semvs_imaging_options)
if(SEMVS_BUILD_TESTS)
  add_executable(semvs_imaging_files_tests files/tests/recording_test.cpp)
  target_link_libraries(semvs_imaging_files_tests PRIVATE semvs_imaging_files opencv_imgcodecs semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_imaging_files_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "bridge")
  # Service level (labels service and bridge: recorded data is the files "bridge").
  add_executable(semvs_imaging_files_service_tests tests/imaging_files_service_test.cpp)
  target_link_libraries(semvs_imaging_files_service_tests PRIVATE semvs_test_harness opencv_core opencv_imgcodecs
    semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_imaging_files_service_tests semvs-imaging semvs)  # semvs: `semvs up` of deploy/lab-sem-recorded.yaml
  gtest_discover_tests(semvs_imaging_files_service_tests DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY ${SEMVS_SOURCE_ROOT} PROPERTIES LABELS "bridge;service" TIMEOUT 180)
endif()
