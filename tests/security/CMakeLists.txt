# DDS-Security tests (ctest label "security"): secured services and CLI,
# participants without credentials (Fast DDS, and Cyclone DDS as a second
# vendor), an identity without permission, tampered/expired material.
find_package(CycloneDDS QUIET)
set(SEMVS_SECURITY_TEST_DEPS semvs semvs-stage)
set(SEMVS_CYCLONE_PEER "")
find_program(SEMVS_IDLC idlc)
if(CycloneDDS_FOUND AND SEMVS_IDLC)
  enable_language(C)
  # The peer's types from the project's IDL, named as fastddsgen -typeros2 names them.
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/cyclone)
  file(MAKE_DIRECTORY ${gen})
  set(idls ${CMAKE_SOURCE_DIR}/idl/Common.idl ${CMAKE_SOURCE_DIR}/idl/Stage.idl)
  add_custom_command(
    OUTPUT ${gen}/StageRos.c ${gen}/StageRos.h
    COMMAND ${CMAKE_COMMAND} "-DIN=${idls}" -DOUT=${gen}/StageRos.idl -P ${CMAKE_CURRENT_SOURCE_DIR}/ros_idl.cmake
    COMMAND ${SEMVS_IDLC} -o ${gen} ${gen}/StageRos.idl
    DEPENDS ${idls} ${CMAKE_CURRENT_SOURCE_DIR}/ros_idl.cmake
    COMMENT "idlc (Cyclone DDS) Stage.idl"
    VERBATIM)
  add_executable(semvs_cyclone_stage_peer cyclone_stage_peer.c ${gen}/StageRos.c)
  target_include_directories(semvs_cyclone_stage_peer PRIVATE ${gen})
  target_link_libraries(semvs_cyclone_stage_peer PRIVATE CycloneDDS::ddsc)
  set_target_properties(semvs_cyclone_stage_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})
  list(APPEND SEMVS_SECURITY_TEST_DEPS semvs_cyclone_stage_peer)
  set(SEMVS_CYCLONE_PEER $<TARGET_FILE:semvs_cyclone_stage_peer>)
endif()

add_executable(semvs_security_service_tests security_service_test.cpp)
target_link_libraries(semvs_security_service_tests PRIVATE semvs_test_harness semvs_security semvs_warnings
                      GTest::gtest_main)
target_compile_definitions(semvs_security_service_tests PRIVATE SEMVS_CYCLONE_PEER="${SEMVS_CYCLONE_PEER}")
add_dependencies(semvs_security_service_tests ${SEMVS_SECURITY_TEST_DEPS})
gtest_discover_tests(semvs_security_service_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "security;service" TIMEOUT 180)
