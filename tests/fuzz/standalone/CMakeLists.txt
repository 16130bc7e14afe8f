# The libFuzzer targets, built by clang (g++ has no -fsanitize=fuzzer) as a
# project of their own from the repo's DDS-free core sources; the main build
# starts it through ExternalProject (tests/fuzz/CMakeLists.txt).
cmake_minimum_required(VERSION 3.25)
project(semvs_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(R ${SEMVS_ROOT})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Ceres REQUIRED)

# The code under test: instrumented for coverage and checked by ASan + UBSan.
set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_library(fuzz_cores STATIC
  ${R}/common/core/src/check.cpp ${R}/common/core/src/status.cpp ${R}/common/core/src/pose.cpp
  ${R}/common/core/src/yaml_options.cpp
  ${R}/services/stage/core/src/types.cpp ${R}/services/stage/core/src/motion.cpp
  ${R}/services/stage/core/src/sim_backend.cpp
  ${R}/services/calibration/core/src/model.cpp ${R}/services/calibration/core/src/json.cpp
  ${R}/services/bridges/hexapod/core/src/gcs_protocol.cpp ${R}/services/console/core/src/protocol.cpp)
target_compile_definitions(fuzz_cores PRIVATE SEMVS_SOURCE_ROOT="${R}")
target_include_directories(fuzz_cores PUBLIC ${R}/common/core/include ${R}/services/stage/core/include
  ${R}/services/calibration/core/include ${R}/services/bridges/hexapod/core/include
  ${R}/services/console/core/include)
target_link_libraries(fuzz_cores PUBLIC Eigen3::Eigen opencv_core yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
  Ceres::ceres)
target_compile_options(fuzz_cores PUBLIC ${SAN} -fsanitize=fuzzer-no-link)
target_link_options(fuzz_cores PUBLIC ${SAN})

foreach(t stage_options stage_commands calibration_json gcs_protocol console_protocol)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/../fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE fuzz_cores)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
