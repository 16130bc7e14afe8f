# Service-level tests of the foundation; each service adds its own under
# services/<name>/ with semvs_add_service_test (cmake/semvs.cmake).
add_subdirectory(common)
add_subdirectory(fuzz)
add_subdirectory(security)  # DDS-Security (docs/security.md)
add_subdirectory(layering)  # the *_core-is-DDS-free configure check
add_subdirectory(options)   # docs/<service>.md option tables match the code
add_subdirectory(stray)     # readers trust only their bound writer (issue 19)
add_subdirectory(fuzzpeer)  # a DDS fuzz peer floods every topic during a run (issue 19)
