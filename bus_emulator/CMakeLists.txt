# The I²C bus model (bus_emulator/README.md; knobs: docs/contracts.md §5.5): pure C++, no
# DDS. The bus process main (DDS side) lives with the transport work and links
# hannibal::bus_emulator.
hannibal_add_library(bus_emulator
  SOURCES src/types.cpp src/bus_model.cpp src/trace_csv.cpp src/stats_json.cpp src/run_files.cpp src/bus_stage.cpp
  DEPS hannibal::model hannibal::lockstep nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog)
target_link_libraries(hannibal_bus_emulator PUBLIC hannibal::scenario)

# The bus process: the model fed from DDS (lockstep or realtime).
hannibal_add_executable(bus_emulator SOURCES main.cpp
  DEPS hannibal::bus_emulator hannibal::cluster spdlog::spdlog)

if(TARGET benchmark::benchmark)
  hannibal_add_executable(bench_bus SOURCES bench/bench_bus.cpp
    DEPS hannibal::bus_emulator benchmark::benchmark)
endif()
