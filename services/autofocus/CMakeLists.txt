# Autofocus (thesis ch. 6): DDS-free core, CLI commands, benchmark, service.
add_library(semvs_autofocus_core STATIC
  core/src/focus_measures.cpp core/src/device_model.cpp core/src/autofocus.cpp
  core/src/sharpness.cpp)
target_include_directories(semvs_autofocus_core PUBLIC core/include)
target_link_libraries(semvs_autofocus_core
  PUBLIC semvs_common_core opencv_core opencv_imgproc Eigen3::Eigen
  PRIVATE semvs_warnings)
# The dfd core's named sharpness functions, when that core is built.
option(SEMVS_AUTOFOCUS_USE_DFD "Autofocus offers the dfd core's sharpness functions" ON)
if(SEMVS_AUTOFOCUS_USE_DFD AND TARGET semvs_dfd_core)
  target_link_libraries(semvs_autofocus_core PRIVATE semvs_dfd_core)
  target_compile_definitions(semvs_autofocus_core PRIVATE SEMVS_AUTOFOCUS_WITH_DFD)
endif()

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_autofocus_core_tests
    core/tests/focus_measures_test.cpp core/tests/device_model_test.cpp
    core/tests/autofocus_test.cpp)
  target_include_directories(semvs_autofocus_core_tests PRIVATE core/tests)
  target_link_libraries(semvs_autofocus_core_tests PRIVATE semvs_autofocus_core semvs_warnings
    GTest::gtest_main)
  gtest_discover_tests(semvs_autofocus_core_tests DISCOVERY_MODE PRE_TEST)
endif()
