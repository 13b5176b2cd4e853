hannibal_add_library(launcher
  SOURCES src/cli.cpp
  DEPS hannibal::scenario
  PRIVATE_DEPS CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
hannibal_add_executable(hannibal SOURCES main.cpp DEPS hannibal::launcher)
