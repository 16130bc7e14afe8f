# dfd: depth-from-defocus estimator (thesis ch. 4, §7.4.2–7.4.3).
add_library(semvs_dfd_core STATIC
  core/src/sharpness.cpp
  core/src/gradient.cpp
  core/src/fourier_blur.cpp
  core/src/depth.cpp
  core/src/particle_filter.cpp
  core/src/estimator.cpp)
target_include_directories(semvs_dfd_core PUBLIC core/include PRIVATE core/src)
target_link_libraries(semvs_dfd_core
  PUBLIC semvs_common_core opencv_core opencv_imgproc Eigen3::Eigen
  PRIVATE opencv_photo semvs_warnings)
# The fused gradient pass and the spectra loops are the hot paths: let GCC vectorise them.
set_source_files_properties(core/src/gradient.cpp core/src/sharpness.cpp core/src/fourier_blur.cpp
  PROPERTIES COMPILE_OPTIONS "-O3")

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_dfd_core_tests
    core/tests/sharpness_test.cpp
    core/tests/gradient_test.cpp
    core/tests/fourier_blur_test.cpp
    core/tests/depth_test.cpp
    core/tests/particle_filter_test.cpp)
  target_link_libraries(semvs_dfd_core_tests PRIVATE semvs_dfd_core semvs_warnings GTest::gtest_main)
  if(TARGET semvs_imaging_core)
    target_link_libraries(semvs_dfd_core_tests PRIVATE semvs_imaging_core)
    target_compile_definitions(semvs_dfd_core_tests PRIVATE SEMVS_DFD_HAVE_SIM=1)
  endif()
  gtest_discover_tests(semvs_dfd_core_tests DISCOVERY_MODE PRE_TEST)
endif()
