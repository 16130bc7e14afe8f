# Stray writers (issue 19): a second participant's frames, outputs, stage
# states and health are ignored by every consumer; the run converges.
add_executable(semvs_stray_peer stray_peer.cpp)
target_link_libraries(semvs_stray_peer PRIVATE semvs_common_dds semvs_warnings)
set_target_properties(semvs_stray_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})

if(SEMVS_BUILD_TESTS AND TARGET semvs-supervisor AND TARGET semvs-imaging)
  # Teach + position under a stray: minutes on a loaded CI machine.
  add_executable(semvs_stray_writer_tests stray_writer_test.cpp)
  target_link_libraries(semvs_stray_writer_tests PRIVATE semvs_test_harness nlohmann_json::nlohmann_json
                        semvs_warnings GTest::gtest_main)
  add_dependencies(semvs_stray_writer_tests semvs_stray_peer semvs semvs-stage semvs-imaging semvs-dfd semvs-servo
                   semvs-supervisor)
  gtest_discover_tests(semvs_stray_writer_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS service TIMEOUT 900)
endif()
