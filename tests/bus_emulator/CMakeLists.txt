hannibal_add_test(bus_emulator_test
  SOURCES timing_test.cpp arbitration_test.cpp duty_queue_test.cpp faults_test.cpp
          time_test.cpp determinism_robustness_test.cpp stats_csv_test.cpp
  DEPS hannibal::bus_emulator
  LABELS "bus_emulator" TIMEOUT 60)
# Replaces the global operator new: its own executable.
hannibal_add_test(bus_emulator_alloc_test
  SOURCES alloc_test.cpp
  DEPS hannibal::bus_emulator
  LABELS "bus_emulator" TIMEOUT 60)
