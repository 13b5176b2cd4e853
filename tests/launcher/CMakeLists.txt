# The `hannibal check` contract: exit 0 and the resolved scenario, or exit 2 and file:line.
add_test(NAME launcher.check_default COMMAND $<TARGET_FILE:hannibal> check ${CMAKE_SOURCE_DIR}/scenarios/default.yaml)
set_tests_properties(launcher.check_default PROPERTIES PASS_REGULAR_EXPRESSION "name: default" LABELS launcher)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_scenario.yaml "name: bad\nbus:\n  loss: 2\n")
add_test(NAME launcher.check_bad_exits_2 COMMAND ${CMAKE_COMMAND}
  -DCMD=$<TARGET_FILE:hannibal> -DARG=${CMAKE_CURRENT_BINARY_DIR}/bad_scenario.yaml -DEXPECT_RC=2
  -DEXPECT_TEXT=bad_scenario.yaml:3:9: -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties(launcher.check_bad_exits_2 PROPERTIES LABELS launcher)
