# Integration tests: real clusters started through `hannibal launch` (docs/contracts.md
# §2.2, §6; issue 7).
# Each test writes under ${CMAKE_CURRENT_BINARY_DIR}/runs/<Suite>.<Test>; every cluster picks
# its own free DDS domain on loopback, so the tests can run in parallel (ctest -j).
hannibal_add_test(integration_test
  SOURCES test_default_run.cpp test_interrupt.cpp test_faults.cpp test_isolation.cpp test_bad_input.cpp
          test_modes.cpp
  DEPS nlohmann_json::nlohmann_json
  LABELS integration
  TIMEOUT 300)
target_compile_definitions(integration_test PRIVATE
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>"
  HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios"
  HANNIBAL_TEST_SCENARIOS="${CMAKE_CURRENT_SOURCE_DIR}/scenarios"
  HANNIBAL_TEST_RUNS="${CMAKE_CURRENT_BINARY_DIR}/runs")
add_dependencies(integration_test hannibal physics_server bus_emulator body_process leg_process)
