hannibal_add_executable(transport_peer SOURCES transport_peer.cpp DEPS hannibal::cluster)
hannibal_add_test(transport_test SOURCES transport_test.cpp DEPS hannibal::cluster NO_DISCOVERY)
# The tests that start transport_peer processes are cluster tests (PROCESSORS, the lock).
set(multiprocess "Transport.TwoProcessesExchangeThousandSamplesWithNoneLost:Transport.ExchangesOnDifferentDomainsDoNotHearEachOther")
hannibal_discover_tests(transport_test FILTER ${multiprocess} CLUSTERS 1 LABELS transport TIMEOUT 90)
hannibal_discover_tests(transport_test FILTER -${multiprocess} LABELS transport TIMEOUT 90)
target_compile_definitions(transport_test PRIVATE TRANSPORT_PEER_PATH="$<TARGET_FILE:transport_peer>")
add_dependencies(transport_test transport_peer)
