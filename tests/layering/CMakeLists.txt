# The configure-time layering check (cmake/check_core_deps.cmake) refuses a
# core library that reaches DDS, and names the chain.
add_test(NAME Layering.CoreReachingDdsFailsTheConfigure
         COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/fixture
                 -B ${CMAKE_CURRENT_BINARY_DIR}/fixture-build
                 -DSEMVS_CHECK_SCRIPT=${CMAKE_SOURCE_DIR}/cmake/check_core_deps.cmake)
set_tests_properties(Layering.CoreReachingDdsFailsTheConfigure PROPERTIES
  PASS_REGULAR_EXPRESSION "core library demo_core reaches DDS: demo_core -> helper ->[ \n]+fastrtps")
