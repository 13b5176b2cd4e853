# Integration tests: real clusters started through `hannibal launch` (docs/contracts.md §2.2, §6). Each test
# writes under ${CMAKE_CURRENT_BINARY_DIR}/runs/<Suite>.<Test>; every cluster leases its own
# free DDS domain on loopback. The cluster tests (one cluster each, or two for isolation)
# are marked as such (hannibal_cluster_properties); the rest start no cluster.
hannibal_add_test(integration_test
  SOURCES test_default_run.cpp test_interrupt.cpp test_faults.cpp test_isolation.cpp test_bad_input.cpp
          test_modes.cpp test_kill_matrix.cpp
  DEPS hannibal::cluster hannibal::model nlohmann_json::nlohmann_json
  NO_DISCOVERY)
set(one_cluster "LaunchDefault.*:LaunchFaults.*:LaunchInterrupt.*:*ClusterMatchesInProcess.*:LaunchModes.RealtimeIsPacedToWallClock:LaunchCentralised.*")
set(two_clusters "LaunchIsolation.*")
# The kill matrix (test_kill_matrix.cpp): one cluster per case, each killed by the test.
set(kill_matrix "All/KillMatrix.*:StoppedController.*")
hannibal_discover_tests(integration_test FILTER ${one_cluster} CLUSTERS 1 LABELS integration TIMEOUT 300)
hannibal_discover_tests(integration_test FILTER ${two_clusters} CLUSTERS 2 LABELS integration TIMEOUT 300)
hannibal_discover_tests(integration_test FILTER ${kill_matrix} CLUSTERS 1 LABELS integration TIMEOUT 120)
hannibal_discover_tests(integration_test FILTER -${one_cluster}:${two_clusters}:${kill_matrix} LABELS integration TIMEOUT 300)
target_compile_definitions(integration_test PRIVATE
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>"
  HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios"
  HANNIBAL_TEST_SCENARIOS="${CMAKE_CURRENT_SOURCE_DIR}/scenarios"
  HANNIBAL_TEST_RUNS="${CMAKE_CURRENT_BINARY_DIR}/runs")
add_dependencies(integration_test hannibal physics_server bus_emulator body_process leg_process)
