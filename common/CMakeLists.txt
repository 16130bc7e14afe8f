add_subdirectory(core)
add_subdirectory(security)
add_subdirectory(dds)
