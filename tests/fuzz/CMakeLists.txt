# libFuzzer targets (ctest -L fuzz): clang builds them in a project of their
# own (standalone/) from the repo's sources (the cores, the option tables, the
# IDL converters over the fastddsgen-generated types of semvs_msgs); each runs
# for a bounded time over the seed corpus in corpus/<target>/.
find_program(SEMVS_CLANGXX NAMES clang++-14 clang++)
find_file(SEMVS_LIBFUZZER libclang_rt.fuzzer-x86_64.a PATHS /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux NO_DEFAULT_PATH)
if(NOT SEMVS_CLANGXX OR NOT SEMVS_LIBFUZZER)
  message(STATUS "fuzz targets off: clang++ or libFuzzer (libclang-rt-14-dev) missing")
  return()
endif()
include(ExternalProject)
set(_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR}/standalone)
ExternalProject_Add(semvs_fuzz_targets
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/standalone
  BINARY_DIR ${_fuzz_bin}
  CMAKE_ARGS -G Ninja -DCMAKE_CXX_COMPILER=${SEMVS_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
             -DSEMVS_ROOT=${SEMVS_SOURCE_ROOT} -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
             -DSEMVS_IDL_GEN=${CMAKE_BINARY_DIR}/idl/gen/semvs_msgs -DSEMVS_MAIN_BUILD=${CMAKE_BINARY_DIR}
  BUILD_ALWAYS ON
  INSTALL_COMMAND "")
# semvs_msgs generates the IDL types the converters' target compiles; the
# cores are linked (uninstrumented) into the targets.
add_dependencies(semvs_fuzz_targets semvs_msgs semvs_calibration_core semvs_tracker_core semvs_servo_core
  semvs_dfd_core semvs_supervisor_report semvs_supervisor_core semvs_autofocus_core semvs_imaging_core
  semvs_bridge_hexapod_core semvs_stage_core semvs_common_core)
# Total budget about two minutes: SEMVS_FUZZ_SECONDS per target (ten targets).
set(SEMVS_FUZZ_SECONDS 10 CACHE STRING "seconds each fuzz target runs under ctest")
foreach(t stage_options stage_commands calibration_json gcs_protocol console_protocol
          msg_converters option_tables scenario recording image_readers)
  add_test(NAME Fuzz.${t}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${_fuzz_bin}/fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
            ${SEMVS_FUZZ_SECONDS} ${CMAKE_BINARY_DIR}/test-logs/fuzz)
  set_tests_properties(Fuzz.${t} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
