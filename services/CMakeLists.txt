# Each service adds itself here: a DDS-free core library (services/<name>/core),
# a thin DDS adapter executable (semvs-<name>), and CLI commands for `semvs`.
# -DSEMVS_SERVICES="imaging;dfd" builds a subset (while others are being edited,
# a service needs only what it links).
set(SEMVS_ALL_SERVICES imaging stage dfd servo autofocus calibration tracker supervisor)
set(SEMVS_SERVICES "${SEMVS_ALL_SERVICES}" CACHE STRING "services to build")
foreach(svc ${SEMVS_ALL_SERVICES})
  if(svc IN_LIST SEMVS_SERVICES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${svc}/CMakeLists.txt)
    add_subdirectory(${svc})
  endif()
endforeach()

# Hardware bridges (services/bridges/<name>/, docs/bridges.md): each its own
# service executable serving the topics of a simulated service.
file(GLOB SEMVS_BRIDGE_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/bridges/*)
foreach(dir ${SEMVS_BRIDGE_DIRS})
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
