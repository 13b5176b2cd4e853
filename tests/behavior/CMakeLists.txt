hannibal_add_test(test_behavior
  SOURCES test_primitives.cpp test_genghis.cpp test_partition.cpp test_network.cpp test_wiring_errors.cpp test_wire_faults.cpp
  DEPS hannibal::behavior
  LABELS behavior)
# Its own executable: it replaces the global operator new to count allocations.
hannibal_add_test(test_behavior_alloc
  SOURCES test_alloc.cpp
  DEPS hannibal::behavior
  LABELS behavior)

if(TARGET benchmark::benchmark)
  hannibal_add_executable(bench_behavior
    SOURCES bench_behavior.cpp
    DEPS hannibal::behavior benchmark::benchmark)
endif()

# A fixed number of ticks of the benchmark network, for instruction counts under callgrind.
hannibal_add_executable(behavior_ticks
  SOURCES behavior_ticks.cpp
  DEPS hannibal::behavior)

# The README's worked example, built and run so that it stays correct.
hannibal_add_executable(behavior_example_leg_lift
  SOURCES ${PROJECT_SOURCE_DIR}/behavior/examples/leg_lift.cpp
  DEPS hannibal::behavior)
add_test(NAME behavior.example_leg_lift COMMAND behavior_example_leg_lift)
set_tests_properties(behavior.example_leg_lift PROPERTIES LABELS behavior
  PASS_REGULAR_EXPRESSION "t=0.34 lift_motor=100\nt=0.35 lift_motor=0")
