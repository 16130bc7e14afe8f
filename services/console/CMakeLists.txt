# console: the operator console page and the Foxglove WebSocket gateway (docs/console.md).
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp)
find_path(ASIO_INCLUDE_DIR asio.hpp)
if(NOT WEBSOCKETPP_INCLUDE_DIR OR NOT ASIO_INCLUDE_DIR)
  message(WARNING "console: libwebsocketpp-dev and libasio-dev are needed (deploy/packages.txt); skipping the console")
  return()
endif()

add_library(semvs_console_core STATIC core/src/protocol.cpp core/src/delivery.cpp core/src/preview.cpp core/src/options.cpp)
target_include_directories(semvs_console_core PUBLIC core/include)
target_link_libraries(semvs_console_core PUBLIC semvs_common_core opencv_core opencv_imgproc opencv_imgcodecs
  PRIVATE nlohmann_json::nlohmann_json semvs_warnings)

semvs_add_options_library(console SOURCES service/console_options_doc.cpp LIBS semvs_console_core)
if(SEMVS_BUILD_TESTS)
  add_executable(semvs_console_core_tests core/tests/protocol_test.cpp core/tests/preview_test.cpp)
  target_link_libraries(semvs_console_core_tests PRIVATE semvs_console_core nlohmann_json::nlohmann_json semvs_warnings GTest::gtest_main)
  gtest_discover_tests(semvs_console_core_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS console)
endif()

# The page, embedded in the executable: nothing is fetched from the internet.
set(SEMVS_CONSOLE_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/console.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/console.css ${CMAKE_CURRENT_SOURCE_DIR}/web/plot.js)
set(SEMVS_CONSOLE_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
add_custom_command(OUTPUT ${SEMVS_CONSOLE_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SEMVS_CONSOLE_ASSETS} "-DFILES=${SEMVS_CONSOLE_WEB}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${SEMVS_CONSOLE_WEB} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "embedding the console page" VERBATIM)

semvs_add_service_executable(console
  SOURCES service/console_service.cpp service/gateway.cpp service/msg_json.cpp service/calls.cpp
          service/http_routes.cpp service/console_catalog.cpp ${SEMVS_CONSOLE_ASSETS}
  LIBS semvs_console_core nlohmann_json::nlohmann_json)
target_include_directories(semvs-console PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
target_compile_definitions(semvs-console PRIVATE ASIO_STANDALONE _WEBSOCKETPP_CPP11_STL_)

# `semvs console` (foreground) and `semvs bench console`.
# websocketpp 0.8 does not compile as C++20 (the `semvs` target's standard):
# the bench's websocket client is an object library built as C++17.
add_library(semvs_console_bench OBJECT tools/bench_console.cpp)
set_target_properties(semvs_console_bench PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(semvs_console_bench PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
target_compile_definitions(semvs_console_bench PRIVATE ASIO_STANDALONE _WEBSOCKETPP_CPP11_STL_)
target_link_libraries(semvs_console_bench PRIVATE semvs_cli_api semvs_common_dds semvs_launcher CLI11::CLI11
  nlohmann_json::nlohmann_json semvs_warnings)
target_sources(semvs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_console.cpp $<TARGET_OBJECTS:semvs_console_bench>)
target_link_libraries(semvs PRIVATE semvs_console_core semvs_common_dds)

# Service-level tests: real processes, a Foxglove client (python3-websockets)
# and headless Chromium driven over the DevTools protocol.
if(SEMVS_BUILD_TESTS AND TARGET semvs-supervisor AND TARGET semvs-servo AND TARGET semvs-dfd AND TARGET semvs-imaging
   AND TARGET semvs-stage AND TARGET semvs-autofocus)
  add_executable(semvs_console_service_tests tests/console_service_test.cpp)
  target_link_libraries(semvs_console_service_tests PRIVATE semvs_test_harness nlohmann_json::nlohmann_json semvs_warnings GTest::gtest_main)
  target_compile_definitions(semvs_console_service_tests PRIVATE
    SEMVS_CONSOLE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests")
  add_dependencies(semvs_console_service_tests semvs-console semvs-supervisor semvs-servo semvs-dfd semvs-imaging
    semvs-stage semvs-autofocus)
  gtest_discover_tests(semvs_console_service_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "console;service" TIMEOUT 1000)
endif()
