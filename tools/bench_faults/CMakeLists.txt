# `semvs bench faults` and `semvs bench soak` (issue 19 item 7,
# docs/reliability.md): the pipeline as processes, faults injected mid-run,
# and the soak's /proc figures.
if(NOT TARGET semvs_common_dds)
  return()
endif()
add_library(semvs_bench_faults STATIC rig.cpp rig_runs.cpp faults.cpp soak.cpp netns_link.cpp)
target_include_directories(semvs_bench_faults PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semvs_bench_faults PUBLIC semvs_common_dds nlohmann_json::nlohmann_json PRIVATE semvs_warnings)
target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli_bench_faults.cpp)
target_link_libraries(semvs PRIVATE semvs_bench_faults)

set(_fault_services semvs-stage semvs-imaging semvs-dfd semvs-servo semvs-supervisor)
if(SEMVS_BUILD_TESTS)
  add_executable(semvs_bench_faults_unit_tests tests/soak_unit_test.cpp)
  target_link_libraries(semvs_bench_faults_unit_tests PRIVATE semvs_bench_faults semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_bench_faults_unit_tests DISCOVERY_MODE PRE_TEST)
  # One fault of each kind mid-run on the pipeline as processes, each in a
  # private network namespace (tools/netns-run.sh as the test's launcher).
  add_executable(semvs_fault_tests tests/fault_rows_test.cpp)
  target_link_libraries(semvs_fault_tests PRIVATE semvs_bench_faults semvs_warnings GTest::gtest_main)
  target_compile_definitions(semvs_fault_tests PRIVATE SEMVS_TEST_BIN_DIR="${SEMVS_BIN_DIR}"
    SEMVS_TEST_LOG_DIR="${CMAKE_BINARY_DIR}/test-logs")
  add_dependencies(semvs_fault_tests ${_fault_services})
  set_target_properties(semvs_fault_tests PROPERTIES CROSSCOMPILING_EMULATOR ${SEMVS_SOURCE_ROOT}/tools/netns-run.sh)
  gtest_discover_tests(semvs_fault_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "service;reliability" TIMEOUT 600 SKIP_RETURN_CODE 77 ENVIRONMENT SEMVS_ROOT=${SEMVS_SOURCE_ROOT})
  # Both benches, short: every row named and recovered, the soak's keys.
  add_test(NAME BenchFaultsSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench faults --smoke --frame-transport copy --json | python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_bench_json.py faults")
  add_test(NAME BenchSoakSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench soak --smoke --frame-transport copy --json | python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_bench_json.py soak")
  set_tests_properties(BenchFaultsSmoke BenchSoakSmoke PROPERTIES TIMEOUT 900 LABELS "service;reliability"
    ENVIRONMENT SEMVS_ROOT=${SEMVS_SOURCE_ROOT})
endif()
