# semvs-bridge-camera: GenICam / GigE Vision cameras through Aravis 0.8, serving
# the imaging topics (docs/bridges.md). Layout of a bridge:
#   core/    DDS-free, Aravis-free: options, settings checks against the
#            camera's limits, frame accounting, the acquisition worker
#   aravis/  the CameraDevice over Aravis (the hardware boundary)
#   service/ the DDS adapter (semvs-bridge-camera)
#   tests/   service-level tests against arv-fake-gv-camera-0.8 (label bridge)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(ARAVIS IMPORTED_TARGET aravis-0.8)
endif()
if(NOT ARAVIS_FOUND)
  message(STATUS "semvs-bridge-camera: aravis-0.8 not found (apt-get install libaravis-dev): not built")
  return()
endif()

add_library(semvs_bridge_camera_core STATIC core/src/options.cpp core/src/accounting.cpp core/src/worker.cpp)
target_include_directories(semvs_bridge_camera_core PUBLIC core/include)
target_link_libraries(semvs_bridge_camera_core PUBLIC semvs_common_core opencv_core yaml-cpp Threads::Threads
  PRIVATE semvs_warnings)

add_library(semvs_bridge_camera_aravis STATIC aravis/aravis_camera.cpp)
target_include_directories(semvs_bridge_camera_aravis PUBLIC aravis)
target_link_libraries(semvs_bridge_camera_aravis PUBLIC semvs_bridge_camera_core PRIVATE PkgConfig::ARAVIS semvs_warnings)

semvs_add_options_library(bridge_camera SOURCES service/bridge_camera_options_doc.cpp LIBS semvs_bridge_camera_core)
semvs_add_service_executable(bridge-camera SOURCES service/camera_bridge_service.cpp
  LIBS semvs_bridge_camera_aravis)

# `semvs bench bridge-camera`
target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_bridge_camera.cpp)
target_link_libraries(semvs PRIVATE semvs_common_dds nlohmann_json::nlohmann_json)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_bridge_camera_core_tests core/tests/camera_core_test.cpp)
  target_link_libraries(semvs_bridge_camera_core_tests PRIVATE semvs_bridge_camera_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_bridge_camera_core_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "bridge")

  # Service-level tests: every test runs in a private network namespace
  # (tools/netns-run.sh, as the test's launcher) against the fake camera.
  add_executable(semvs_bridge_camera_tests tests/camera_bridge_test.cpp tests/camera_pipeline_test.cpp
    tests/lab_deployment_test.cpp tests/fake_camera.cpp)
  target_link_libraries(semvs_bridge_camera_tests PRIVATE semvs_test_harness semvs_launcher semvs_bridge_camera_core
    opencv_core semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_bridge_camera_tests semvs-bridge-camera)
  # The rig pipeline: both bridges on their protocol peers (needs the hexapod bridge).
  if(TARGET semvs-bridge-hexapod AND TARGET semvs_gcs_emulator_driver)
    target_sources(semvs_bridge_camera_tests PRIVATE tests/rig_pipeline_test.cpp)
    target_link_libraries(semvs_bridge_camera_tests PRIVATE semvs_gcs_emulator_driver)
    add_dependencies(semvs_bridge_camera_tests semvs-bridge-hexapod)
  endif()
  foreach(peer semvs-stage semvs-dfd semvs-servo)  # the stage-pose and pipeline tests
    if(TARGET ${peer})
      add_dependencies(semvs_bridge_camera_tests ${peer})
    endif()
  endforeach()
  set_target_properties(semvs_bridge_camera_tests PROPERTIES
    CROSSCOMPILING_EMULATOR ${SEMVS_SOURCE_ROOT}/tools/netns-run.sh)
  gtest_discover_tests(semvs_bridge_camera_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "bridge;service" TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()

if(SEMVS_BUILD_TESTS)
  # The bench runs (fake camera + bridge in a private namespace) and prints its keys.
  add_test(NAME BridgeCameraBenchSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench bridge-camera --frames 60 --grabs 5 --json | python3 -c \"import json,sys; d=json.load(sys.stdin); assert all(k in d for k in ('fps','lost','grab_p50_ms','grab_p99_ms','uptime')) and d['frames']==60 and d['grabs']==5, d\"")
  set_tests_properties(BridgeCameraBenchSmoke PROPERTIES LABELS "bridge" TIMEOUT 180)
endif()
