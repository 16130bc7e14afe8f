# `semvs selftest`: checks a running rig over DDS (cli_selftest.cpp); the
# DDS-free report (table, JSON, exit code) is its own small library.
add_library(semvs_selftest_report STATIC selftest_report.cpp)
target_include_directories(semvs_selftest_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semvs_selftest_report PRIVATE nlohmann_json::nlohmann_json semvs_warnings)

target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli_selftest.cpp)
target_link_libraries(semvs PRIVATE semvs_selftest_report semvs_common_dds)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_selftest_report_tests tests/selftest_report_test.cpp)
  target_link_libraries(semvs_selftest_report_tests PRIVATE semvs_selftest_report nlohmann_json::nlohmann_json
    semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_selftest_report_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "bridge" TIMEOUT 60)
  # Against the simulated rig (stage, imaging, calibration): real processes, real DDS.
  add_executable(semvs_selftest_service_tests tests/selftest_service_test.cpp)
  target_link_libraries(semvs_selftest_service_tests PRIVATE semvs_test_harness nlohmann_json::nlohmann_json
    semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_selftest_service_tests semvs)
  gtest_discover_tests(semvs_selftest_service_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "bridge;service" TIMEOUT 300)
endif()
