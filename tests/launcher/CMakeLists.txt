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

# The §6.3 gait properties from `hannibal launch --in-process` runs, and one short cluster
# run per gait. One ctest entry per group of tests that examine the same runs (a gtest
# filter), so each run is simulated once and the groups run in parallel; every gtest test
# of gait_test.cpp must be in exactly one group.
hannibal_add_test(gait_test SOURCES gait_test.cpp DEPS hannibal::launcher NO_DISCOVERY)
target_compile_definitions(gait_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/gait_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(gait_test hannibal physics_server bus_emulator body_process leg_process)
set(gait_group_filters
  tripod "Gaits/*/tripod" ripple "Gaits/*/ripple" slow_wave "Gaits/*/slow_wave" speed "GaitSpeed.*"
  transitions "GaitTransitions.*" transitions.speeding_up "SpeedingUp/EveryTransition.*"
  transitions.slowing_down "SlowingDown/EveryTransition.*" steering "Steering.*" stand "Stand.*"
  hosting "Hosting.*" slopes.tripod "Slopes/*_tripod" slopes.ripple "Slopes/*_ripple"
  obstacles.tripod "Obstacles/*_tripod" obstacles.ripple "Obstacles/*_ripple"
  rough_course "Course/RoughCourse.*/tripod" rough_course.ripple "Course/RoughCourse.*/ripple"
  bus_latency "BusLatency*" bus_loss "BusLoss.*" fault_tolerance "FaultTolerance.*"
  fault_tolerance.onsets "Onsets/FiveLeggedOnset.*"
  fault_tolerance.recognition "Onsets/LockedSwingOnset.*"
  fault_tolerance.limp_extension "Onsets/LimpExtensionOnset.*"
  fault_tolerance.corners "CornerMatrix.*"
  fault_tolerance.cleared_sensors "FaultTolerance/ClearedSensors.*")
hannibal_cluster_properties(one_cluster 1)
foreach(gait tripod ripple slow_wave)
  list(APPEND gait_group_filters cluster.${gait} "Cluster/*/${gait}")
endforeach()
# Every group in both lockstep settings: gait.<group> with the default actuation delay (1,
# pipelined) and gait.delay0.<group> with 0 (docs/architecture.md, "Pipelined lockstep").
foreach(setting default delay0)
  if(setting STREQUAL "default")
    set(prefix "gait")
    set(env "HANNIBAL_TEST_ACTUATION_DELAY=")
  else()
    set(prefix "gait.${setting}")
    set(env "HANNIBAL_TEST_ACTUATION_DELAY=0")
  endif()
  set(gait_groups ${gait_group_filters})
  while(gait_groups)
    list(POP_FRONT gait_groups group filter)
    add_test(NAME ${prefix}.${group} COMMAND gait_test --gtest_filter=${filter})
    # A filter that selects nothing must not pass silently.
    set_tests_properties(${prefix}.${group} PROPERTIES TIMEOUT 300 LABELS "launcher;gait"
      ENVIRONMENT "${env}" FAIL_REGULAR_EXPRESSION "\\[  PASSED  \\] 0 tests")
    if(group MATCHES "^cluster\\.")
      set_tests_properties(${prefix}.${group} PROPERTIES ${one_cluster})
    endif()
  endwhile()
  # gait.speed compares the three gaits' runs: it reads what gait.tripod, gait.ripple and
  # gait.slow_wave simulated instead of simulating them again.
  foreach(gait tripod ripple slow_wave)
    set_tests_properties(${prefix}.${gait} PROPERTIES FIXTURES_SETUP ${prefix}_${gait}_run)
  endforeach()
  set_tests_properties(${prefix}.speed PROPERTIES
    FIXTURES_REQUIRED "${prefix}_tripod_run;${prefix}_ripple_run;${prefix}_slow_wave_run")
endforeach()

# Faults on behaviour wires (the missed hold of L2's cut hold wire, a delay within and past
# the hold's lead, a stuck hold): in the default lockstep setting only, whose rough-course
# run has the lone L2 hold the tests look for (the wire-fault machinery does not depend on
# the setting).
add_test(NAME gait.wire_faults COMMAND gait_test --gtest_filter=WireFaults.*)
set_tests_properties(gait.wire_faults PROPERTIES TIMEOUT 300 LABELS "launcher;gait"
  ENVIRONMENT "HANNIBAL_TEST_ACTUATION_DELAY=" FAIL_REGULAR_EXPRESSION "\\[  PASSED  \\] 0 tests")

hannibal_add_test(inject_test SOURCES inject_test.cpp DEPS hannibal::launcher NO_DISCOVERY)
hannibal_discover_tests(inject_test CLUSTERS 1 LABELS launcher TIMEOUT 300)
target_compile_definitions(inject_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/inject_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(inject_test hannibal physics_server bus_emulator body_process leg_process)

# `hannibal sweep`: experiment files, resume, aggregation; whole sweeps in-process and one
# on the cluster (a cluster test: its runs take a domain lease each, one at a time).
hannibal_add_test(sweep_test SOURCES sweep_test.cpp DEPS hannibal::launcher NO_DISCOVERY)
target_compile_definitions(sweep_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/sweep_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(sweep_test hannibal physics_server bus_emulator body_process leg_process)
hannibal_discover_tests(sweep_test FILTER "-SweepCluster.*:SweepCampaign.*" LABELS launcher
  TIMEOUT 300 TEST_PREFIX "launcher.")
# The shipped fault campaigns and three cheap experiments, whole (two runs at a time: both
# cores), and their committed results (experiments/results/*.md) checked against what they
# measure.
foreach(campaign IN ITEMS fault_campaign.flat:OnFlatGround* fault_campaign.rough:OnTheRoughCourse*
                 experiment.bus_load:BusLoad* experiment.burst_loss:BurstLoss*
                 experiment.loss_rough:LossRough*)
  string(REPLACE ":" ";" parts "${campaign}")
  list(GET parts 0 name)
  list(GET parts 1 filter)
  add_test(NAME launcher.${name} COMMAND sweep_test --gtest_filter=SweepCampaign.${filter})
  set_tests_properties(launcher.${name} PROPERTIES TIMEOUT 600 PROCESSORS 2
    LABELS launcher FAIL_REGULAR_EXPRESSION "\\[  PASSED  \\] 0 tests")
endforeach()
hannibal_discover_tests(sweep_test FILTER "SweepCluster.*" CLUSTERS 1 LABELS launcher TIMEOUT 300
  TEST_PREFIX "launcher.")

# The README's fault-campaign tables are the committed results' (scripts/fault-table).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME launcher.readme_fault_tables
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/readme_fault_tables.py
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(launcher.readme_fault_tables PROPERTIES LABELS launcher TIMEOUT 60)

# `hannibal drive`: commands into a running cluster (realtime: M and heading follow them;
# lockstep: the driven run replays from its scenario.yaml to the same bytes).
hannibal_add_test(drive_test SOURCES drive_test.cpp DEPS hannibal::launcher NO_DISCOVERY)
hannibal_discover_tests(drive_test CLUSTERS 1 LABELS launcher TIMEOUT 300 TEST_PREFIX "launcher.")
target_compile_definitions(drive_test PRIVATE HANNIBAL_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}/drive_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(drive_test hannibal physics_server bus_emulator body_process leg_process)

# `hannibal drive`'s keys and help line (no DDS).
hannibal_add_test(drive_keys_test SOURCES drive_keys_test.cpp DEPS hannibal::launcher LABELS launcher
  TEST_PREFIX "launcher.")

# `hannibal drive` checks its --send items before it touches DDS: exit 2, naming the key.
foreach(case IN ITEMS "bad_key|speed=3|unknown key 'speed': expected gait, turn or direction"
                      "bad_gait|gait=gallop|key 'gait': expected stand, slow_wave, ripple or tripod, got 'gallop'"
                      "turn_out_of_range|turn=1.5|key 'turn': expected a number in [-1, 1]"
                      "not_key_value|ripple|'ripple' is not key=value")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 item)
  list(GET parts 2 text)
  add_test(NAME launcher.drive_rejects.${name} COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:hannibal> -DSUBCOMMAND=drive -DOPTION=--domain=0 "-DARG=--send=${item}"
    -DEXPECT_RC=2 "-DEXPECT_TEXT=${text}" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(launcher.drive_rejects.${name} PROPERTIES LABELS launcher TIMEOUT 30)
endforeach()

# The network of a multi-host run (`--interface`, `--peers` of drive and inject): checked
# before DDS is touched, exit 2 naming the option.
foreach(case IN ITEMS "drive|bad_peer|--peers=1.2.3|--send=gait=ripple|network peer '1.2.3': expected an IPv4 address"
                      "drive|no_interface|--interface=nosuch0|--send=gait=ripple|--interface 'nosuch0': no such network interface"
                      "inject|bad_peer|--peers=10.0.0.1,x|{t: 0, bus: {loss: 0.1}}|network peer 'x': expected an IPv4 address")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 command)
  list(GET parts 1 name)
  list(GET parts 2 option)
  list(GET parts 3 arg)
  list(GET parts 4 text)
  add_test(NAME launcher.${command}_network_rejects.${name} COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:hannibal> -DSUBCOMMAND=${command} -DOPTION=--domain=0 -DOPTION2=${option}
    "-DARG=${arg}" -DEXPECT_RC=2 "-DEXPECT_TEXT=${text}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(launcher.${command}_network_rejects.${name} PROPERTIES LABELS launcher TIMEOUT 30)
endforeach()

# The placement file of multi-host runs (hosts.hpp): parsing and every error.
hannibal_add_test(hosts_test SOURCES hosts_test.cpp DEPS hannibal::launcher LABELS launcher)

# The HMAC of the agents' domain samples (agent_auth.hpp): every field counts, the token too.
hannibal_add_test(agent_auth_test SOURCES agent_auth_test.cpp DEPS hannibal::launcher LABELS launcher)

# A host agent against a hand-made launcher on loopback (agent_test.cpp): forged, replayed
# and late requests refused, a restarted agent not replayed its earlier run's requests.
hannibal_add_test(agent_test SOURCES agent_test.cpp DEPS hannibal::launcher NO_DISCOVERY)
hannibal_discover_tests(agent_test CLUSTERS 1 LABELS launcher TIMEOUT 120 TEST_PREFIX "launcher.")
target_compile_definitions(agent_test PRIVATE HANNIBAL_TEST_RUNS="${CMAKE_CURRENT_BINARY_DIR}/agent_runs"
  HANNIBAL_BIN="$<TARGET_FILE:hannibal>" HANNIBAL_SCENARIOS="${CMAKE_SOURCE_DIR}/scenarios")
add_dependencies(agent_test hannibal physics_server bus_emulator body_process leg_process)
