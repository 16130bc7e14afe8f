# The `semvs` binary. Services add their commands with
#   target_sources(semvs PRIVATE cli_<name>.cpp)
#   target_link_libraries(semvs PRIVATE semvs_<name>_core)
add_subdirectory(../launcher ${CMAKE_CURRENT_BINARY_DIR}/launcher)
add_executable(semvs main.cpp cli_system.cpp bench_transport.cpp
  bench_transport_util.cpp bench_transport_zc.cpp bench_transport_lab.cpp)
add_library(semvs_cli_api INTERFACE)
target_include_directories(semvs_cli_api INTERFACE include)
target_link_libraries(semvs PRIVATE semvs_cli_api semvs_common_core semvs_common_dds semvs_launcher
  CLI11::CLI11 nlohmann_json::nlohmann_json semvs_warnings)
set_target_properties(semvs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_sources(semvs PRIVATE cli_security.cpp bench_transport_secure.cpp)  # DDS-Security (docs/security.md)
