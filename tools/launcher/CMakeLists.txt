# The launcher library: `semvs up`, the demo and tests start deployments with it.
add_library(semvs_launcher STATIC src/launcher.cpp)
target_include_directories(semvs_launcher PUBLIC include)
target_link_libraries(semvs_launcher PUBLIC semvs_common_dds PRIVATE semvs_warnings)
