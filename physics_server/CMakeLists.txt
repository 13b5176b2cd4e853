# The physics WORLD library: Bullet multibody, terrain, servos, sensors, faults. The DDS
# process main is built on top of it (elsewhere); Bullet stays private.

hannibal_add_library(physics_server
  SOURCES src/physics_stage.cpp src/world.cpp src/world_build.cpp src/terrain.cpp src/sensors.cpp src/scripted_gait.cpp
          src/telemetry_csv.cpp src/telemetry_rows.cpp
  DEPS hannibal::model hannibal::lockstep
  PRIVATE_DEPS PkgConfig::BULLET spdlog::spdlog nlohmann_json::nlohmann_json)
# Bullet's headers are not warning-clean: include them as system headers.
target_include_directories(hannibal_physics_server SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(hannibal_physics_server PUBLIC hannibal::scenario)

# The physics process: the world fed from DDS (lockstep or realtime).
hannibal_add_executable(physics_server SOURCES main.cpp
  DEPS hannibal::physics_server hannibal::cluster spdlog::spdlog)

# µs per physics step and per control tick, standing and walking (see README.md).
hannibal_add_executable(bench_physics
  SOURCES bench/bench_physics.cpp
  DEPS hannibal::physics_server)
