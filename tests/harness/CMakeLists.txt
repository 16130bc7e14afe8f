# The service-level test harness (see include/semvs/testing/harness.h).
add_library(semvs_test_harness STATIC src/harness.cpp)
target_include_directories(semvs_test_harness PUBLIC include)
target_link_libraries(semvs_test_harness PUBLIC semvs_common_dds GTest::gtest PRIVATE semvs_warnings)
target_compile_definitions(semvs_test_harness PRIVATE
  SEMVS_TEST_BIN_DIR="${SEMVS_BIN_DIR}" SEMVS_TEST_LOG_DIR="${CMAKE_BINARY_DIR}/test-logs" SEMVS_SOURCE_ROOT="${SEMVS_SOURCE_ROOT}")
