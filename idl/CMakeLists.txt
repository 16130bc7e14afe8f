# Topic types: generated with fastddsgen -typeros2 into the build tree at build
# time (never committed). Type names read like ROS 2's (semvs::msg::dds_::Frame_).
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(SEMVS_IDLS Common Image Imaging FramePlain Stage Dfd Servo Autofocus Calibration Tracker Supervisor)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen/semvs_msgs)
file(MAKE_DIRECTORY ${GEN_DIR})
set(GEN_SOURCES)
# One fastddsgen at a time: once, two parallel runs made one of them read an
# empty Common.idl through its preprocessor ("mismatched input '<EOF>'").
set_property(GLOBAL APPEND PROPERTY JOB_POOLS semvs_fastddsgen=1)
foreach(idl ${SEMVS_IDLS})
  set(outs ${GEN_DIR}/${idl}.cxx ${GEN_DIR}/${idl}.h
           ${GEN_DIR}/${idl}PubSubTypes.cxx ${GEN_DIR}/${idl}PubSubTypes.h)
  file(GLOB deps ${CMAKE_CURRENT_SOURCE_DIR}/*.idl)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${FASTDDSGEN} -typeros2 -replace -d ${GEN_DIR}
            -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${idl}.idl
    DEPENDS ${deps}
    COMMENT "fastddsgen ${idl}.idl"
    JOB_POOL semvs_fastddsgen
    VERBATIM)
  list(APPEND GEN_SOURCES ${GEN_DIR}/${idl}.cxx ${GEN_DIR}/${idl}PubSubTypes.cxx)
endforeach()

add_library(semvs_msgs STATIC ${GEN_SOURCES})
# Consumers include "semvs_msgs/Frame.h" etc.
target_include_directories(semvs_msgs PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen ${GEN_DIR})
target_link_libraries(semvs_msgs PUBLIC fastcdr fastrtps)
target_compile_options(semvs_msgs PRIVATE -w)
