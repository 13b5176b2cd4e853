# The `hannibal check` contract: exit 0 and the resolved scenario, or exit 2 and file:line.
add_test(NAME launcher.check_default COMMAND $<TARGET_FILE:hannibal> check ${CMAKE_SOURCE_DIR}/scenarios/default.yaml)
set_tests_properties(launcher.check_default PROPERTIES PASS_REGULAR_EXPRESSION "name: default" LABELS launcher)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_scenario.yaml "name: bad\nbus:\n  loss: 2\n")
add_test(NAME launcher.check_bad_exits_2 COMMAND ${CMAKE_COMMAND}
  -DCMD=$<TARGET_FILE:hannibal> -DARG=${CMAKE_CURRENT_BINARY_DIR}/bad_scenario.yaml -DEXPECT_RC=2
  -DEXPECT_TEXT=bad_scenario.yaml:3:9: -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties(launcher.check_bad_exits_2 PROPERTIES LABELS launcher)

# Malformed and hostile scenarios (issue 17 and what the fuzzers found): exit 2 with
# file:line, never a crash. The table is shared with tests/scenario/bad_input_test.cpp.
set(bad_input_dir ${CMAKE_SOURCE_DIR}/tests/scenario/bad_input)
file(STRINGS ${bad_input_dir}/expected.txt bad_input_rows REGEX "^[^#]")
foreach(row IN LISTS bad_input_rows)
  string(REGEX MATCH "^([^ ]+) ([0-9]+) " _ "${row}")
  set(file ${CMAKE_MATCH_1})
  set(line ${CMAKE_MATCH_2})
  string(REGEX REPLACE "\\.yaml$" "" case "${file}")
  add_test(NAME launcher.check_rejects.${case} COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:hannibal> -DARG=${bad_input_dir}/${file} -DEXPECT_RC=2
    -DEXPECT_TEXT=${bad_input_dir}/${file}:${line}: -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(launcher.check_rejects.${case} PROPERTIES LABELS launcher TIMEOUT 30)
endforeach()

# `hannibal inject` checks its fault string before it touches DDS: exit 2 with a position.
foreach(case IN ITEMS "bad_range|{t: 1, bus: {loss: 2}}|<fault>:1:20: key 'fault.bus.loss'"
                      "complex_key|{? [a]: 1}|complex '?' key"
                      "empty|   |<fault>:1:1: empty fault"
                      "not_a_mapping|[1, 2]|<fault>:1:1: key 'fault': expected a mapping"
                      "alias|{t: &x 1, bus: {loss: *x}}|anchors")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 fault)
  list(GET parts 2 text)
  add_test(NAME launcher.inject_rejects.${name} COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:hannibal> -DSUBCOMMAND=inject -DOPTION=--domain=0 "-DARG=${fault}" -DEXPECT_RC=2
    "-DEXPECT_TEXT=${text}" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(launcher.inject_rejects.${name} PROPERTIES LABELS launcher TIMEOUT 30)
endforeach()

# The §6.3 gait properties, from real cluster runs (nine processes over DDS).
# One ctest entry for the whole binary, so each gait is simulated once and shared by the
# tests that examine it.
add_executable(gait_test gait_test.cpp)
target_link_libraries(gait_test PRIVATE hannibal::warnings hannibal::launcher GTest::gtest GTest::gtest_main)
target_compile_definitions(gait_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/gait_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>")
add_dependencies(gait_test hannibal physics_server bus_emulator body_process leg_process)
add_test(NAME gait.paper_properties COMMAND gait_test)
set_tests_properties(gait.paper_properties PROPERTIES TIMEOUT 300 LABELS "launcher;gait" COST 1000)

hannibal_add_test(inject_test SOURCES inject_test.cpp DEPS hannibal::launcher LABELS "launcher;multiprocess" TIMEOUT 300)
target_compile_definitions(inject_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/inject_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(inject_test hannibal physics_server bus_emulator body_process leg_process)
