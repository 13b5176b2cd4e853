# Multi-host runs on network namespaces (issue 16): root or CAP_NET_ADMIN, else skipped.
# One namespace lab at a time (RESOURCE_LOCK netns) and one cluster (hannibal_cluster).
add_executable(delay_hub delay_hub.cpp)
target_link_libraries(delay_hub PRIVATE hannibal::warnings)
hannibal_add_test(multihost_test
  SOURCES multihost_test.cpp
  DEPS hannibal::cluster hannibal::model hannibal::transport nlohmann_json::nlohmann_json
  NO_DISCOVERY)
target_compile_definitions(multihost_test PRIVATE
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>"
  HANNIBAL_DELAY_HUB="$<TARGET_FILE:delay_hub>"
  HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios"
  HANNIBAL_TEST_RUNS="${CMAKE_CURRENT_BINARY_DIR}/runs")
add_dependencies(multihost_test hannibal delay_hub physics_server bus_emulator body_process leg_process)
foreach(test Multihost.ThreeHostsMatchOneHost Multihost.ProcessFaultsOnARemoteHostMatchOneHost
        Multihost.AgentKilledEndsTheRunNamingTheHost
        Multihost.LinkDownEndsTheRunNamingTheHost Multihost.DriveAndInjectFromAnotherHostReachTheRun
        MultihostLoopback.WrongTokenIsRefusedAndLogged
        MultihostLoopback.AgentRefusesAnOpenTokenFile)
  add_test(NAME multihost.${test} COMMAND multihost_test --gtest_filter=${test})
  set_tests_properties(multihost.${test} PROPERTIES
    LABELS multihost TIMEOUT 240 PROCESSORS 2 RESOURCE_LOCK "netns;${HANNIBAL_CLUSTER_LOCK}"
    FIXTURES_REQUIRED multihost_netns
    SKIP_REGULAR_EXPRESSION "network namespaces cannot be created here")
endforeach()
add_test(NAME multihost.cleanup COMMAND multihost_test --gtest_filter=MultihostCleanup.StaleNamespaces)
set_tests_properties(multihost.cleanup PROPERTIES LABELS multihost TIMEOUT 60
  FIXTURES_CLEANUP multihost_netns RESOURCE_LOCK netns
  SKIP_REGULAR_EXPRESSION "network namespaces cannot be created here")
