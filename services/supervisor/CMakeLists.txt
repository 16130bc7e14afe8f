# supervisor: composes the services into the hybrid 6-DoF pipeline (thesis ch. 5).
# Layout (docs/adding-a-service.md): core/ (the law and the loop, DDS-free),
# service/ (the DDS adapter), tools/ (the CLI commands, the benchmark, the
# in-process loop sim/ and the run report report/), tests/.
add_library(semvs_supervisor_core STATIC core/src/hybrid.cpp core/src/position_loop.cpp)
target_include_directories(semvs_supervisor_core PUBLIC core/include)
target_link_libraries(semvs_supervisor_core PUBLIC semvs_common_core semvs_stage_core opencv_imgproc PRIVATE semvs_warnings)

# The run report (HTML, CSV, plots) and its retention: "report/report.h".
add_library(semvs_supervisor_report STATIC tools/report/report.cpp tools/report/retention.cpp)
target_include_directories(semvs_supervisor_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(semvs_supervisor_report PUBLIC semvs_supervisor_core opencv_imgcodecs PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_supervisor_core_tests core/tests/hybrid_test.cpp core/tests/position_loop_test.cpp)
  target_link_libraries(semvs_supervisor_core_tests PRIVATE semvs_supervisor_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_supervisor_core_tests DISCOVERY_MODE PRE_TEST)
  add_executable(semvs_supervisor_report_tests tools/report/tests/retention_test.cpp)
  target_link_libraries(semvs_supervisor_report_tests PRIVATE semvs_supervisor_report semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_supervisor_report_tests DISCOVERY_MODE PRE_TEST)
endif()

# The in-process loop (simulator + servo + dfd cores + this core): benchmarks and tools.
# "sim/sim_position.h", "pose_json.h" resolve under tools/.
if(TARGET semvs_imaging_core AND TARGET semvs_servo_core AND TARGET semvs_dfd_core)
  add_library(semvs_supervisor_sim STATIC tools/sim/sim_position.cpp tools/sim/sim_io.cpp)
  target_include_directories(semvs_supervisor_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
  target_link_libraries(semvs_supervisor_sim PUBLIC semvs_supervisor_core semvs_supervisor_report semvs_imaging_core semvs_servo_core
    semvs_dfd_core semvs_stage_core PRIVATE semvs_warnings)
  if(TARGET semvs_tracker_core)
    target_link_libraries(semvs_supervisor_sim PUBLIC semvs_tracker_core)
    target_compile_definitions(semvs_supervisor_sim PRIVATE SEMVS_HAVE_TRACKER)
  endif()
  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_position.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_position.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_demo.cpp)
  target_link_libraries(semvs PRIVATE semvs_supervisor_sim)
  if(SEMVS_BUILD_TESTS)
    add_executable(semvs_supervisor_sim_tests tools/sim/tests/sim_position_test.cpp)
    target_link_libraries(semvs_supervisor_sim_tests PRIVATE semvs_supervisor_sim semvs_warnings GTest::gtest_main)
    gtest_discover_tests(semvs_supervisor_sim_tests DISCOVERY_MODE PRE_TEST)
  endif()
endif()

semvs_add_options_library(supervisor SOURCES service/supervisor_options.cpp LIBS semvs_supervisor_report)
if(SEMVS_BUILD_TESTS AND TARGET semvs_common_dds)
  # The adapter's IDL <-> core conversions (no processes).
  add_executable(semvs_supervisor_msg_tests tests/supervisor_msg_test.cpp service/supervisor_msg.cpp)
  target_include_directories(semvs_supervisor_msg_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semvs_supervisor_msg_tests PRIVATE semvs_supervisor_core semvs_common_dds semvs_warnings
    GTest::gtest_main)
  gtest_discover_tests(semvs_supervisor_msg_tests DISCOVERY_MODE PRE_TEST)
endif()
semvs_add_service_executable(supervisor SOURCES service/supervisor_service.cpp service/supervisor_teach.cpp
  service/position_io_dds.cpp service/supervisor_msg.cpp
  LIBS semvs_supervisor_core semvs_supervisor_report semvs_supervisor_options semvs_stage_core)

if(TARGET semvs-servo AND TARGET semvs-dfd AND TARGET semvs-imaging AND TARGET semvs-stage)
  semvs_add_service_test(semvs_supervisor_service_tests SOURCES tests/supervisor_service_test.cpp
    DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage)
  # Issue 15: teach → depth map (dfd) → position, no truth inputs.
  semvs_add_service_test(semvs_supervisor_teach_depth_map_tests SOURCES tests/supervisor_teach_depth_map_test.cpp
    DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage)
  # Issue 15, item 2: the G-peak step sizes from dfd's learned optics (refused with none, configured fallback).
  semvs_add_service_test(semvs_supervisor_optics_tests SOURCES tests/supervisor_optics_test.cpp
    DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage)
  semvs_add_service_test(semvs_supervisor_modes_tests SOURCES tests/supervisor_modes_test.cpp
    DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage)
  if(TARGET semvs-tracker)
    semvs_add_service_test(semvs_supervisor_pose_tests SOURCES tests/supervisor_pose_test.cpp
      DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage semvs-tracker)
  endif()
endif()
if(TARGET semvs_supervisor_sim AND TARGET semvs-servo AND TARGET semvs-dfd AND TARGET semvs-imaging AND TARGET semvs-stage)
  semvs_add_service_test(semvs_supervisor_equivalence_tests SOURCES tests/supervisor_equivalence_test.cpp
    LIBS semvs_supervisor_sim DEPENDS semvs-supervisor semvs-servo semvs-dfd semvs-imaging semvs-stage)
endif()
if(TARGET semvs-calibration AND TARGET semvs-imaging AND TARGET semvs-stage)
  semvs_add_service_test(semvs_supervisor_calibrate_tests SOURCES tests/supervisor_calibrate_test.cpp
    DEPENDS semvs-supervisor semvs-calibration semvs-imaging semvs-stage)
endif()
if(SEMVS_BUILD_TESTS AND TARGET semvs_supervisor_sim)
  add_test(NAME Supervisor.BenchPositionSmoke
    COMMAND sh -c "$<TARGET_FILE:semvs> bench position --smoke --json | python3 -c \"import json,sys; j=json.load(sys.stdin); assert j['scenarios'] and 'success_rate' in j and 'compute_ms_per_iteration' in j and 'final_error' in j['scenarios'][0] and j['loop'] == 'semvs::supervisor::RunPosition' and j['actuator'] == 'stage core'\"")
  set_tests_properties(Supervisor.BenchPositionSmoke PROPERTIES TIMEOUT 300 ENVIRONMENT SEMVS_ROOT=${SEMVS_SOURCE_ROOT})
endif()
# Issue 15: the demo's JSON names its priors; by default the height map is
# measured (not the simulator's truth) and no truth is listed for it. A short
# run (a few iterations: convergence is not the point, the exit code is not checked).
if(SEMVS_BUILD_TESTS AND TARGET semvs-supervisor AND TARGET semvs-dfd AND TARGET semvs-autofocus)
  set(_demo_out ${CMAKE_CURRENT_BINARY_DIR}/demo-json-smoke)
  add_test(NAME Supervisor.DemoJsonPriors
    COMMAND sh -c "rm -rf ${_demo_out}; $<TARGET_FILE:semvs> demo --json --quiet --no-autofocus --max-iterations 3 --out ${_demo_out} > ${_demo_out}.json; python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_demo_json.py ${_demo_out}.json")
  set_tests_properties(Supervisor.DemoJsonPriors PROPERTIES TIMEOUT 600 ENVIRONMENT SEMVS_ROOT=${SEMVS_SOURCE_ROOT})
endif()
