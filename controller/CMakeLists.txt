# Hannibal's behaviour network, described once for every host (body, L1..R3).
hannibal_add_library(controller
  SOURCES src/hannibal_network.cpp src/leg_agents.cpp src/rough_terrain_agents.cpp src/fault_agents.cpp src/body_agents.cpp src/io.cpp src/node.cpp src/params.cpp src/satellite.cpp src/wire_faults.cpp
  DEPS hannibal::behavior hannibal::model hannibal::scenario)
