hannibal_add_test(test_behavior
  SOURCES test_primitives.cpp test_genghis.cpp test_partition.cpp test_network.cpp test_wiring_errors.cpp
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
