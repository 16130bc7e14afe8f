add_executable(semvs_test_peer test_peer.cpp)
target_link_libraries(semvs_test_peer PRIVATE semvs_common_dds semvs_warnings)
set_target_properties(semvs_test_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})

add_executable(semvs-echo echo_service.cpp)
target_link_libraries(semvs-echo PRIVATE semvs_common_dds semvs_warnings)
set_target_properties(semvs-echo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})

semvs_add_service_test(semvs_foundation_tests SOURCES foundation_test.cpp DEPENDS semvs_test_peer semvs-echo)

if(SEMVS_BUILD_TESTS)
  add_test(NAME Lab.TwoHostsViaDiscoveryServer
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lab_two_hosts.sh $<TARGET_FILE:semvs_test_peer> ${SEMVS_SOURCE_ROOT})
  set_tests_properties(Lab.TwoHostsViaDiscoveryServer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS service)
endif()

# Options refused at start (issue 19): real service processes, exit code 2.
if(TARGET semvs-supervisor AND TARGET semvs-stage)
  semvs_add_service_test(semvs_options_tests SOURCES options_test.cpp DEPENDS semvs-supervisor semvs-stage)
endif()
# Zero-copy frames (issue 21): FrameInput / ZeroCopyFrameWriter between real processes.
add_executable(semvs_frame_peer frame_peer.cpp)
target_link_libraries(semvs_frame_peer PRIVATE semvs_common_dds semvs_warnings)
set_target_properties(semvs_frame_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SEMVS_BIN_DIR})
if(SEMVS_BUILD_TESTS)
  add_test(NAME Transport.ZeroCopyAndCopyingReaders
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/zero_copy_frames.sh $<TARGET_FILE:semvs_frame_peer>)
  set_tests_properties(Transport.ZeroCopyAndCopyingReaders PROPERTIES TIMEOUT 180 LABELS "service;transport")
  add_test(NAME Transport.ZeroCopyMiddlewareDeliveryInPlaceFill
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/zero_copy_middleware.sh $<TARGET_FILE:semvs_frame_peer>)
  set_tests_properties(Transport.ZeroCopyMiddlewareDeliveryInPlaceFill PROPERTIES TIMEOUT 180 LABELS "service;transport")
  add_test(NAME Transport.ZeroCopyFallbackAcrossNamespaces
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/zero_copy_fallback.sh $<TARGET_FILE:semvs_frame_peer>)
  set_tests_properties(Transport.ZeroCopyFallbackAcrossNamespaces PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180
                       LABELS "service;transport")
  add_test(NAME Transport.BenchLabSmoke
           COMMAND ${SEMVS_BIN_DIR}/semvs bench transport --lab --smoke --no-ddsperf --require-no-loss --json)
  # Two namespaces, a discovery server, 30 frames of 1024x768 across the veth
  # pair, no loss. Re-enabled after the publisher waits for the first frame's
  # acknowledgement before streaming (the reader could match the writer later
  # than the writer matched it, and lose what left the writer's history) and
  # the row names a peer that wrote no result line instead of throwing.
  set_tests_properties(Transport.BenchLabSmoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180 LABELS "service;transport")
endif()
