hannibal_add_library(transport
  SOURCES src/error.cpp src/config.cpp src/qos.cpp src/dds.cpp src/signals.cpp src/types.cpp src/process.cpp src/control.cpp src/process_main.cpp src/lockstep_server.cpp
  DEPS hannibal::idl hannibal::scenario CycloneDDS::ddsc Threads::Threads spdlog::spdlog
  PRIVATE_DEPS CLI11::CLI11)
