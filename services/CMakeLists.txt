# Each service adds itself here: a DDS-free core library (services/<name>/core),
# a thin DDS adapter executable (semvs-<name>), and CLI commands for `semvs`.
foreach(svc imaging stage dfd servo autofocus calibration tracker supervisor)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${svc}/CMakeLists.txt)
    add_subdirectory(${svc})
  endif()
endforeach()
