hannibal_add_executable(transport_peer SOURCES transport_peer.cpp DEPS hannibal::cluster)
hannibal_add_test(transport_test SOURCES transport_test.cpp DEPS hannibal::cluster TIMEOUT 90 LABELS "transport;multiprocess")
target_compile_definitions(transport_test PRIVATE TRANSPORT_PEER_PATH="$<TARGET_FILE:transport_peer>")
add_dependencies(transport_test transport_peer)
