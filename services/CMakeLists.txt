# Each service adds itself here: a DDS-free core library (services/<name>/core),
# a thin DDS adapter executable (semvs-<name>), and CLI commands for `semvs`.
# -DSEMVS_SERVICES="imaging;dfd" builds a subset (while others are being edited,
# a service needs only what it links).
set(SEMVS_ALL_SERVICES imaging stage dfd servo autofocus calibration tracker supervisor console)
set(SEMVS_SERVICES "${SEMVS_ALL_SERVICES}" CACHE STRING "services to build")
foreach(svc ${SEMVS_ALL_SERVICES})
  if(svc IN_LIST SEMVS_SERVICES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${svc}/CMakeLists.txt)
    add_subdirectory(${svc})
  endif()
endforeach()
