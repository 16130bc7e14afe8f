# Stage: a DDS-free core (motion model, validation, sim backend) and, once the
# DDS layer exists, the service adapter semvs-stage and the `semvs stage` CLI.
add_library(semvs_stage_core STATIC
  core/src/types.cpp core/src/motion.cpp core/src/sim_backend.cpp)
target_include_directories(semvs_stage_core PUBLIC core/include)
target_link_libraries(semvs_stage_core PUBLIC semvs_common_core PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_stage_core_tests
    core/tests/validate_test.cpp core/tests/motion_test.cpp core/tests/sim_backend_test.cpp)
  target_link_libraries(semvs_stage_core_tests PRIVATE semvs_stage_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_stage_core_tests DISCOVERY_MODE PRE_TEST)
endif()
