hannibal_add_test(test_physics_server
  SOURCES test_terrain.cpp test_world.cpp test_sensors_faults.cpp test_gait.cpp test_physics_stage.cpp
    test_telemetry_csv.cpp test_telemetry_rows.cpp
  DEPS hannibal::physics_server
  LABELS physics_server
  TIMEOUT 120)
