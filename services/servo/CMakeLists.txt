# servo: photometric visual servoing (thesis §3.2, §5.1).
#  semvs_servo_core  DDS-free algorithm library (feature, interaction matrix,
#                    laws, coarse alignment, diagnostics, kinematic stage)
#  semvs_servo_sim   closed loop against the simulator (needs semvs_imaging_core)
#  semvs CLI commands `servo-sim` and `bench servo`; semvs-servo (DDS adapter).
add_library(semvs_servo_core STATIC
  core/src/photometric.cpp
  core/src/coarse.cpp
  core/src/kinematic_stage.cpp)
target_include_directories(semvs_servo_core PUBLIC core/include)
target_link_libraries(semvs_servo_core
  PUBLIC semvs_common_core Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_servo_core_tests
    core/tests/photometric_test.cpp
    core/tests/coarse_test.cpp
    core/tests/kinematic_stage_test.cpp)
  target_link_libraries(semvs_servo_core_tests PRIVATE semvs_servo_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_servo_core_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "Servo.")
endif()

if(TARGET semvs_imaging_core AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/src/closed_loop.cpp)
  add_library(semvs_servo_sim STATIC core/src/closed_loop.cpp core/src/fd_check.cpp)
  target_include_directories(semvs_servo_sim PUBLIC core/include)
  target_link_libraries(semvs_servo_sim PUBLIC semvs_servo_core semvs_imaging_core PRIVATE semvs_warnings)

  target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_servo.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_servo.cpp)
  target_link_libraries(semvs PRIVATE semvs_servo_sim opencv_imgcodecs)
  if(VISP_FOUND)
    # ViSP is GPL: it is linked only into this separate comparison executable,
    # which `semvs bench servo` runs as a child process; never into semvs,
    # the servo core or the service.
    add_executable(semvs-servo-visp-peer tools/visp_peer.cpp)
    target_include_directories(semvs-servo-visp-peer SYSTEM PRIVATE ${VISP_INCLUDE_DIRS})
    target_link_libraries(semvs-servo-visp-peer PRIVATE ${VISP_LIBRARIES} opencv_imgcodecs)
    set_target_properties(semvs-servo-visp-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
    add_dependencies(semvs semvs-servo-visp-peer)
  endif()

  if(SEMVS_BUILD_TESTS)
    # Two binaries of ~20-30 s each: finite differences, closed loops.
    add_executable(semvs_servo_sim_tests core/tests/sim_jacobian_test.cpp)
    target_link_libraries(semvs_servo_sim_tests PRIVATE semvs_servo_sim semvs_warnings GTest::gtest_main)
    gtest_discover_tests(semvs_servo_sim_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "Servo.")
    add_executable(semvs_servo_loop_tests core/tests/closed_loop_test.cpp)
    target_link_libraries(semvs_servo_loop_tests PRIVATE semvs_servo_sim semvs_warnings GTest::gtest_main)
    gtest_discover_tests(semvs_servo_loop_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "Servo.")
    add_test(NAME Servo.BenchSmoke
      COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/core/tests/check_bench_json.py $<TARGET_FILE:semvs>)
    set_tests_properties(Servo.BenchSmoke PROPERTIES TIMEOUT 300)
  endif()
endif()

# DDS adapter semvs-servo and its service-level test (docs/adding-a-service.md).
# The service's option table (docs/servo.md; tests/options), DDS-free.
semvs_add_options_library(servo SOURCES service/servo_options.cpp LIBS semvs_servo_core opencv_imgcodecs)
if(SEMVS_BUILD_TESTS)
  add_executable(semvs_servo_options_tests tests/servo_options_test.cpp)
  target_link_libraries(semvs_servo_options_tests PRIVATE semvs_servo_options yaml-cpp semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_servo_options_tests DISCOVERY_MODE PRE_TEST)
endif()

if(TARGET semvs_common_dds AND COMMAND semvs_add_service_executable)
  semvs_add_service_executable(servo SOURCES service/servo_service.cpp service/servo_msg.cpp service/depth_map_input.cpp
    service/hand_eye_input.cpp
    LIBS semvs_servo_options)
  semvs_add_service_test(semvs_servo_service_tests SOURCES tests/servo_service_test.cpp
    LIBS semvs_servo_core opencv_imgproc DEPENDS semvs-servo)
  semvs_add_service_test(semvs_servo_depth_map_tests SOURCES tests/servo_depth_map_test.cpp
    LIBS opencv_imgproc DEPENDS semvs-servo)
endif()
