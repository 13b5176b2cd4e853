# Hannibal's behaviour network: the figure-9 coupling table and every AFSM kind, driven
# through built networks (one host's, or the whole robot's); and a host node's handling of
# the bus frame status.
hannibal_add_test(test_controller
  SOURCES test_gaits.cpp test_leg_agents.cpp test_body_agents.cpp test_node_bus.cpp
    test_posture.cpp test_rough_terrain.cpp test_fault_agents.cpp test_satellite.cpp
  DEPS hannibal::controller
  LABELS controller
  TEST_PREFIX "controller.")
