hannibal_add_library(launcher
  SOURCES src/cli.cpp src/supervisor.cpp src/hosts.cpp src/agent.cpp src/agent_auth.cpp src/remote.cpp src/analysis.cpp src/summary.cpp src/run_dir.cpp src/cluster_run.cpp src/launch.cpp src/report.cpp src/inprocess.cpp src/drive.cpp
          src/sweep_experiment.cpp src/sweep_results.cpp src/sweep_run.cpp
  DEPS hannibal::scenario hannibal::cluster hannibal::viewer hannibal::controller hannibal::physics_server hannibal::bus_emulator
       nlohmann_json::nlohmann_json
  PRIVATE_DEPS CLI11::CLI11 spdlog::spdlog yaml-cpp OpenSSL::Crypto)
hannibal_add_executable(hannibal SOURCES main.cpp DEPS hannibal::launcher)
