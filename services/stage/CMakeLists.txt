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

# DDS adapter, CLI and service-level tests (docs/adding-a-service.md).
add_library(semvs_stage_msg STATIC service/stage_msg.cpp)
target_include_directories(semvs_stage_msg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semvs_stage_msg PUBLIC semvs_stage_core semvs_common_dds nlohmann_json::nlohmann_json
  PRIVATE semvs_warnings)

# The adapter (stage_adapter.h) is shared with the hardware bridges (services/bridges/*).
semvs_add_options_library(stage SOURCES service/stage_options.cpp LIBS semvs_stage_core)
add_library(semvs_stage_adapter STATIC service/stage_service.cpp)
target_include_directories(semvs_stage_adapter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/service)
target_link_libraries(semvs_stage_adapter PUBLIC semvs_stage_msg semvs_stage_options PRIVATE semvs_warnings)

semvs_add_service_executable(stage SOURCES service/stage_main.cpp LIBS semvs_stage_adapter)

target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_stage.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_stage.cpp)
target_link_libraries(semvs PRIVATE semvs_stage_msg semvs_common_dds)

if(SEMVS_BUILD_TESTS)
  # The velocity commander these tests kill is `semvs bench stage-peer`.
  set(_stage_test_deps semvs-stage semvs)
  if(TARGET semvs-imaging)  # the imaging-follows-stage test needs it (skipped otherwise)
    list(APPEND _stage_test_deps semvs-imaging)
  endif()
  semvs_add_service_test(semvs_stage_service_tests SOURCES tests/stage_service_test.cpp
    LIBS opencv_imgproc DEPENDS ${_stage_test_deps})
  add_test(NAME StageBench.SmokeJsonHasTheFigures
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_bench_json.py $<TARGET_FILE:semvs>)
  set_tests_properties(StageBench.SmokeJsonHasTheFigures PROPERTIES LABELS service TIMEOUT 180)
endif()
