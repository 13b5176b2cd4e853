# The one tick loop of the cluster, without DDS: attendance, the barrier, pacing, fault
# timing and the stage interface that physics and the bus implement. The processes run it
# over DDS (cluster/), the in-process mode over direct calls.
hannibal_add_library(lockstep
  SOURCES src/attendance.cpp src/lateness.cpp src/server.cpp
  DEPS hannibal::scenario hannibal::model nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog)
