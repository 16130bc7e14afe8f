# semvs_security: the rig's DDS-Security material (DDS-free): the access table
# (roles.cpp, the one source of permissions and docs/security.md's table),
# the governance/permissions documents, and the PKI (OpenSSL, ECDSA P-256).
find_package(OpenSSL REQUIRED)
add_library(semvs_security STATIC src/roles.cpp src/documents.cpp src/openssl_util.cpp src/pki.cpp src/verify.cpp)
target_include_directories(semvs_security PUBLIC include)
# Topic names only (a header of constants): the library links no DDS.
target_include_directories(semvs_security PRIVATE ${CMAKE_SOURCE_DIR}/common/dds/include)
target_link_libraries(semvs_security PUBLIC semvs_common_core PRIVATE OpenSSL::Crypto semvs_warnings)

if(SEMVS_BUILD_TESTS)
  add_executable(semvs_security_tests tests/security_test.cpp)
  target_link_libraries(semvs_security_tests PRIVATE semvs_security OpenSSL::Crypto semvs_warnings GTest::gtest_main)
  target_compile_definitions(semvs_security_tests PRIVATE SEMVS_SOURCE_ROOT="${SEMVS_SOURCE_ROOT}")
  gtest_discover_tests(semvs_security_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS security)
endif()
