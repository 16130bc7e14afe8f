# semvs_common_core: the DDS-free part of common/ that algorithm cores link.
add_library(semvs_common_core STATIC
  src/check.cpp src/status.cpp src/pose.cpp src/yaml_options.cpp src/log.cpp src/lifecycle.cpp src/process.cpp
  src/shm_clean.cpp src/domain_lock.cpp src/noise_level.cpp src/padded_spectrum.cpp src/image_file.cpp)
target_include_directories(semvs_common_core PUBLIC include)
target_link_libraries(semvs_common_core
  PUBLIC Eigen3::Eigen opencv_core opencv_imgcodecs yaml-cpp spdlog::spdlog
  PRIVATE semvs_warnings)
set_source_files_properties(src/yaml_options.cpp PROPERTIES
  COMPILE_DEFINITIONS SEMVS_SOURCE_ROOT="${SEMVS_SOURCE_ROOT}")

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_common_core_tests tests/pose_test.cpp tests/status_test.cpp tests/lifecycle_test.cpp tests/shm_clean_test.cpp
                                         tests/option_table_test.cpp tests/padded_spectrum_test.cpp
                                         tests/image_file_test.cpp)
  target_link_libraries(semvs_common_core_tests PRIVATE semvs_common_core semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_common_core_tests DISCOVERY_MODE PRE_TEST)
endif()
