# Hannibal over DDS: the topics and their types, the common process main, the server side
# of the tick loop (lockstep/ over DDS) and the controller side (lockstep client), fault <->
# RunControl conversion, the status heartbeat, and the one way to start and reap a process.
hannibal_add_library(cluster
  SOURCES src/types.cpp src/process.cpp src/process_main.cpp src/control.cpp src/realtime.cpp src/server_process.cpp src/spawn.cpp
          src/sample_checks.cpp src/drive.cpp
  DEPS hannibal::transport hannibal::idl hannibal::lockstep hannibal::scenario hannibal::model spdlog::spdlog
  PRIVATE_DEPS CLI11::CLI11)
