# Pure DDS: RAII over the Cyclone C API, QoS presets, the loopback configuration, domain
# leases, signals that trigger waitsets. Nothing of Hannibal's (that is cluster/).
hannibal_add_library(transport
  SOURCES src/error.cpp src/config.cpp src/qos.cpp src/dds.cpp src/signals.cpp src/process.cpp
  DEPS CycloneDDS::ddsc Threads::Threads spdlog::spdlog)
