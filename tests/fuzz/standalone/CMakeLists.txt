# The libFuzzer targets, built by clang (g++ has no -fsanitize=fuzzer) as a
# project of their own from the repo's sources; the main build starts it
# through ExternalProject (tests/fuzz/CMakeLists.txt) and passes the
# directory of the fastddsgen-generated types (SEMVS_IDL_GEN).
cmake_minimum_required(VERSION 3.25)
project(semvs_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(R ${SEMVS_ROOT})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d photo)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)

# The code under test: instrumented for coverage and checked by ASan + UBSan.
set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# Instrumented: the code under test, i.e. the readers of outside input (the
# option tables, the scenario loader and samples, the recording reader, the
# calibration-file reader, the protocol parsers) and what they call that is
# cheap to build. Algorithm cores that are only called downstream are linked
# from the main (g++) build, uninstrumented (SEMVS_MAIN_LIBS), which keeps
# this build to a few minutes.
set(S ${R}/services)
add_library(fuzz_cores STATIC
  ${R}/common/core/src/check.cpp ${R}/common/core/src/status.cpp ${R}/common/core/src/pose.cpp
  ${R}/common/core/src/yaml_options.cpp ${R}/common/core/src/image_file.cpp
  ${S}/stage/core/src/types.cpp ${S}/stage/core/src/motion.cpp ${S}/stage/core/src/sim_backend.cpp
  ${S}/calibration/core/src/model.cpp ${S}/calibration/core/src/json.cpp ${S}/calibration/core/src/hand_eye_json.cpp
  ${S}/bridges/hexapod/core/src/gcs_protocol.cpp ${S}/bridges/hexapod/core/src/gcs_options.cpp
  ${S}/bridges/camera/core/src/options.cpp
  ${S}/console/core/src/protocol.cpp ${S}/console/core/src/options.cpp
  ${S}/imaging/core/src/samples.cpp ${S}/imaging/core/src/scenario.cpp
  ${S}/imaging/core/src/column_control.cpp ${S}/imaging/files/src/recording.cpp
  ${S}/autofocus/service/autofocus_options.cpp ${S}/supervisor/service/supervisor_options.cpp
  ${S}/servo/service/servo_options.cpp ${S}/tracker/service/tracker_options.cpp
  ${S}/imaging/service/imaging_options.cpp ${S}/dfd/service/dfd_options.cpp ${S}/stage/service/stage_options.cpp
  ${S}/calibration/service/calibration_options.cpp)
target_compile_definitions(fuzz_cores PRIVATE SEMVS_SOURCE_ROOT="${R}")
target_include_directories(fuzz_cores PUBLIC ${R}/common/core/include
  ${S}/stage/core/include ${S}/calibration/core/include ${S}/bridges/hexapod/core/include
  ${S}/bridges/camera/core/include ${S}/console/core/include ${S}/dfd/core/include ${S}/servo/core/include
  ${S}/imaging/core/include ${S}/imaging/files/include ${S}/tracker/core/include ${S}/supervisor/core/include
  ${S}/autofocus/core/include ${S}/supervisor/tools ${S}/autofocus/service ${S}/supervisor/service
  ${S}/servo/service ${S}/tracker/service ${S}/imaging/service ${S}/dfd/service ${S}/stage/service
  ${S}/calibration/service)
target_link_libraries(fuzz_cores PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
  opencv_photo yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json Ceres::ceres Threads::Threads)
target_compile_options(fuzz_cores PUBLIC ${SAN} -fsanitize=fuzzer-no-link)
target_link_options(fuzz_cores PUBLIC ${SAN})
# The main build's libraries the instrumented code calls into (g++-built,
# the same libstdc++; the servo core's OpenMP is libgomp).
set(SEMVS_MAIN_LIBS)
foreach(l services/calibration/libsemvs_calibration_core services/tracker/libsemvs_tracker_core
          services/servo/libsemvs_servo_core services/dfd/libsemvs_dfd_core
          services/supervisor/libsemvs_supervisor_report services/supervisor/libsemvs_supervisor_core
          services/autofocus/libsemvs_autofocus_core services/imaging/libsemvs_imaging_core
          services/bridges/hexapod/libsemvs_bridge_hexapod_core services/stage/libsemvs_stage_core
          common/core/libsemvs_common_core)
  list(APPEND SEMVS_MAIN_LIBS ${SEMVS_MAIN_BUILD}/${l}.a)
endforeach()

# The IDL -> core converters: the generated types (and their TypeSupport,
# whose deserialize is the wire path), common/dds/convert.cpp and every
# service's *_msg.cpp.
set(G ${SEMVS_IDL_GEN})
set(_gen)
foreach(idl Common Image Imaging FramePlain Stage Dfd Servo Autofocus Calibration Tracker Supervisor)
  list(APPEND _gen ${G}/${idl}.cxx ${G}/${idl}PubSubTypes.cxx)
endforeach()
add_library(fuzz_msgs STATIC ${_gen} ${R}/common/dds/src/convert.cpp
  ${S}/stage/service/stage_msg.cpp ${S}/servo/service/servo_msg.cpp ${S}/dfd/service/dfd_msg.cpp
  ${S}/calibration/service/calibration_msg.cpp ${S}/tracker/service/tracker_msg.cpp
  ${S}/supervisor/service/supervisor_msg.cpp ${S}/imaging/service/imaging_msg.cpp
  ${S}/servo/service/depth_map_input.cpp)
target_include_directories(fuzz_msgs PUBLIC ${G}/.. ${G} ${R}/common/dds/include ${S})
target_link_libraries(fuzz_msgs PUBLIC fuzz_cores fastcdr fastrtps)
# The generated code stores a wire enum value into an enum without a fixed
# underlying type: UBSan's enum check would flag every out-of-range value
# at its first load (docs/reliability.md, Fuzzing); the converters' refusal
# of such values is what the target asserts instead.
target_compile_options(fuzz_msgs PUBLIC -fno-sanitize=enum)
set_source_files_properties(${_gen} PROPERTIES COMPILE_OPTIONS -w)

set(SEMVS_FUZZ_TARGETS stage_options stage_commands calibration_json gcs_protocol console_protocol
    msg_converters option_tables scenario recording image_readers)
foreach(t ${SEMVS_FUZZ_TARGETS})
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/../fuzz_${t}.cpp)
  set(_own fuzz_cores)
  if(t STREQUAL msg_converters)
    set(_own fuzz_msgs fuzz_cores)
  endif()
  # One group: the instrumented libraries and the main build's resolve each other.
  target_link_libraries(fuzz_${t} PRIVATE ${_own} -Wl,--start-group ${_own} ${SEMVS_MAIN_LIBS} -Wl,--end-group
    gomp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
