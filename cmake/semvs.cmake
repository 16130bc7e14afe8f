# Helpers every service's CMakeLists uses.
#
# semvs_add_service_executable(<svc> SOURCES a.cpp ... LIBS semvs_<svc>_core ...)
#   → executable semvs-<svc> in ${CMAKE_BINARY_DIR}/bin, linking the DDS layer.
# semvs_add_service_test(<name> SOURCES t.cpp ... [LIBS ...] [DEPENDS semvs-x ...])
#   → a gtest executable using the service-level harness (tests/harness),
#     registered with ctest, label "service".
set(SEMVS_BIN_DIR ${CMAKE_BINARY_DIR}/bin)

function(semvs_add_service_executable svc)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(semvs-${svc} ${A_SOURCES})
  target_link_libraries(semvs-${svc} PRIVATE semvs_common_dds ${A_LIBS} semvs_warnings)
  set_target_properties(semvs-${svc} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})
  add_dependencies(semvs semvs-${svc})  # `./semvs` builds every service it can launch
endfunction()

function(semvs_add_service_test name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS;DEPENDS" ${ARGN})
  if(NOT SEMVS_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE semvs_test_harness ${A_LIBS} semvs_warnings GTest::gtest_main)
  if(A_DEPENDS)
    add_dependencies(${name} ${A_DEPENDS})
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS service TIMEOUT 180)
endfunction()

# semvs_add_options_library(<svc> SOURCES a_options.cpp ...)
#   → DDS-free library semvs_<svc>_options holding the service's OptionTable.
#   Its sources define `semvs::OptionDoc semvs::OptionDocOf_<svc>()`;
#   tests/options checks that Markdown against docs/<page>.md.
function(semvs_add_options_library svc)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_library(semvs_${svc}_options STATIC ${A_SOURCES})
  target_include_directories(semvs_${svc}_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/service)
  target_link_libraries(semvs_${svc}_options PUBLIC semvs_common_core ${A_LIBS} PRIVATE semvs_warnings)
  set_property(GLOBAL APPEND PROPERTY SEMVS_OPTION_DOCS ${svc})
endfunction()
