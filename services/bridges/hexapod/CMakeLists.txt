# semvs-bridge-hexapod: the stage service over a PI GCS 2.0 hexapod controller
# (TCP). A DDS-free core (protocol, connection, the StageBackend) and the stage
# service's own adapter. Tests run against tests/bridges/gcs_emulator.py, a
# controller emulator written from PI's public command reference.
add_library(semvs_bridge_hexapod_core STATIC
  core/src/gcs_protocol.cpp core/src/gcs_connection.cpp core/src/gcs_options.cpp core/src/gcs_hexapod.cpp)
target_include_directories(semvs_bridge_hexapod_core PUBLIC core/include)
target_link_libraries(semvs_bridge_hexapod_core PUBLIC semvs_stage_core PRIVATE semvs_warnings)

semvs_add_options_library(bridge_hexapod SOURCES service/bridge_hexapod_options_doc.cpp
  LIBS semvs_bridge_hexapod_core semvs_stage_options)
semvs_add_service_executable(bridge-hexapod SOURCES service/bridge_hexapod_main.cpp
  LIBS semvs_stage_adapter semvs_bridge_hexapod_core)

# Drives the controller emulator (tests/bridges/gcs_emulator.py) for the tests and the benchmark.
add_library(semvs_gcs_emulator_driver STATIC tools/emulator_driver/gcs_emulator_process.cpp)
target_include_directories(semvs_gcs_emulator_driver PUBLIC tools/emulator_driver)
target_link_libraries(semvs_gcs_emulator_driver PUBLIC semvs_common_core PRIVATE semvs_warnings)

target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_bridge_hexapod.cpp)
target_link_libraries(semvs PRIVATE semvs_bridge_hexapod_core semvs_gcs_emulator_driver semvs_stage_msg
  semvs_common_dds)

if(SEMVS_BUILD_TESTS)
  # Core tests: the backend against the emulator process, no DDS.
  add_executable(semvs_bridge_hexapod_core_tests core/tests/gcs_protocol_test.cpp core/tests/gcs_hexapod_test.cpp)
  target_link_libraries(semvs_bridge_hexapod_core_tests PRIVATE semvs_bridge_hexapod_core semvs_gcs_emulator_driver
    semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_bridge_hexapod_core_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "bridge" TIMEOUT 120)
  # Service-level: the bridge through real DDS with the stage CLI, the bench smoke run.
  add_executable(semvs_bridge_hexapod_service_tests tests/bridge_hexapod_service_test.cpp)
  target_link_libraries(semvs_bridge_hexapod_service_tests PRIVATE semvs_test_harness semvs_gcs_emulator_driver
    semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_bridge_hexapod_service_tests semvs-bridge-hexapod semvs)
  gtest_discover_tests(semvs_bridge_hexapod_service_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "bridge;service" TIMEOUT 180)
endif()

if(SEMVS_BUILD_TESTS)
  add_test(NAME BridgeHexapodBench.SmokeJsonHasTheFigures
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_bench_json.py $<TARGET_FILE:semvs>)
  set_tests_properties(BridgeHexapodBench.SmokeJsonHasTheFigures PROPERTIES LABELS "bridge;service" TIMEOUT 180)
endif()
