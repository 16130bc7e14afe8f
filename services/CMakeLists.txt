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
# Hardware bridges: separate executables serving the topics of a service.
if("stage" IN_LIST SEMVS_SERVICES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bridges/hexapod/CMakeLists.txt)
  add_subdirectory(bridges/hexapod)
endif()

# Camera bridge (docs/bridges.md): serves the imaging topics; needs imaging's libraries.
if("imaging" IN_LIST SEMVS_SERVICES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bridges/camera/CMakeLists.txt)
  add_subdirectory(bridges/camera)
endif()
