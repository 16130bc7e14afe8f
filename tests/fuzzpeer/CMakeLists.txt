# DDS fuzz peer (issue 19, item 5): random and malformed samples on every
# topic while a positioning run goes on; the run converges or stops safely.
add_library(semvs_fuzz_samples STATIC fuzz_samples.cpp)
target_include_directories(semvs_fuzz_samples PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semvs_fuzz_samples PUBLIC semvs_common_dds PRIVATE semvs_warnings)

add_executable(semvs_fuzz_peer fuzz_peer.cpp)
target_link_libraries(semvs_fuzz_peer PRIVATE semvs_fuzz_samples semvs_common_dds semvs_warnings)
set_target_properties(semvs_fuzz_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})

if(SEMVS_BUILD_TESTS AND TARGET semvs-supervisor AND TARGET semvs-imaging)
  add_executable(semvs_fuzz_peer_tests fuzz_peer_test.cpp)
  target_link_libraries(semvs_fuzz_peer_tests PRIVATE semvs_test_harness nlohmann_json::nlohmann_json
                        semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_fuzz_peer_tests semvs_fuzz_peer semvs semvs-stage semvs-imaging semvs-dfd semvs-servo
                   semvs-supervisor)
  gtest_discover_tests(semvs_fuzz_peer_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "service;reliability"
                       TIMEOUT 300)
endif()

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_fuzz_samples_tests fuzz_samples_test.cpp)
  target_link_libraries(semvs_fuzz_samples_tests PRIVATE semvs_fuzz_samples semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_fuzz_samples_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS reliability)
endif()

# In one process, real participants: valid samples behind malformed ones.
if(SEMVS_BUILD_TESTS)
  add_executable(semvs_malformed_drain_tests malformed_drain_test.cpp)
  target_include_directories(semvs_malformed_drain_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semvs_malformed_drain_tests PRIVATE semvs_common_dds semvs_warnings GTest::gtest_main)
  set_target_properties(semvs_malformed_drain_tests PROPERTIES CROSSCOMPILING_EMULATOR ${SEMVS_SOURCE_ROOT}/tools/netns-run.sh)
  gtest_discover_tests(semvs_malformed_drain_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "service;reliability"
                       TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
