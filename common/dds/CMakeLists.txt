# semvs_common_dds: the DDS layer (participant, typed readers/writers,
# dispatcher, request/reply, health, managed-service base). Only service
# adapters and tools link it; algorithm cores never do.
add_library(semvs_common_dds STATIC
  src/participant.cpp src/signals.cpp src/dispatcher.cpp src/health.cpp
  src/convert.cpp src/service.cpp src/frame_transport.cpp src/writer_binding.cpp src/safe_type.cpp)
target_include_directories(semvs_common_dds PUBLIC include)
target_link_libraries(semvs_common_dds
  PUBLIC semvs_common_core semvs_security semvs_msgs fastrtps fastcdr CLI11::CLI11 yaml-cpp Threads::Threads
  PRIVATE semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_common_dds_tests tests/convert_test.cpp tests/options_test.cpp tests/safe_type_test.cpp)
  target_link_libraries(semvs_common_dds_tests PRIVATE semvs_common_dds semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_common_dds_tests DISCOVERY_MODE PRE_TEST)
endif()

if(SEMVS_BUILD_TESTS)
  # Loaned samples (issue 21); the use-after-return case runs in ASan builds.
  add_executable(semvs_loan_tests tests/loan_test.cpp)
  target_link_libraries(semvs_loan_tests PRIVATE semvs_common_dds semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_loan_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS transport TIMEOUT 120)
endif()

if(SEMVS_BUILD_TESTS)
  # Readers trust only their bound writer (issue 19): real participants in one process.
  add_executable(semvs_writer_binding_tests tests/binding_test.cpp)
  target_link_libraries(semvs_writer_binding_tests PRIVATE semvs_common_dds semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_writer_binding_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS service TIMEOUT 120)
endif()
