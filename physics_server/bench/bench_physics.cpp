// µs per physics step and per control tick for the default Hannibal world, standing and
// walking (the scripted tripod), on flat ground and on rocks; then the physics cost in ms of
// wall (and CPU) per simulated second of the walking tripod at 1, 2 and 5 ms steps, one
// line each: "ms_per_sim_s step_ms=<s> wall=<ms> cpu=<ms> x_end_m=<m>" for bench scripts.
//   bench_physics [sim_seconds_per_case (default 10)] [solver_iterations (default 10)]
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/scripted_gait.hpp"
#include "hannibal/physics_server/world.hpp"

namespace {

using hannibal::physics::ScriptedTripod;
using hannibal::physics::World;

struct Result {
  double us_per_tick;      // wall clock
  double us_per_step;      // wall clock
  double cpu_us_per_step;  // this process's CPU time (less sensitive to a busy machine)
  double cpu_ms_per_sim_s;
  double wall_ms_per_sim_s;
  double distance;
};

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Result run(bool walk, const std::vector<hannibal::scenario::TerrainFeature>& terrain,
           double seconds, int iterations, double step_ms) {
  const hannibal::model::RobotModel& m = hannibal::model::kHannibal;
  hannibal::scenario::PhysicsConfig cfg;
  cfg.solver_iterations = iterations;
  cfg.step_ms = step_ms;
  World w(m, cfg, terrain, 1);
  ScriptedTripod gait(m);
  constexpr double kTick = 0.01;
  const auto ticks = static_cast<long>(seconds / kTick);
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_seconds();
  for (long k = 0; k < ticks; ++k) {
    if (walk) {
      const auto cmds = gait.commands(w.sim_time());
      for (int leg = 0; leg < hannibal::model::kNumLegs; ++leg)
        w.set_leg_command(leg, cmds[static_cast<std::size_t>(leg)]);
    }
    w.step_tick(kTick);
    for (int leg = 0; leg < hannibal::model::kNumLegs; ++leg) (void)w.leg_sensors(leg);
    (void)w.body_sensors();
    (void)w.telemetry();
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  const double cpu_us = 1e6 * (cpu_seconds() - c0);
  const auto steps = static_cast<double>(w.physics_steps());
  return {us / static_cast<double>(ticks), us / steps,         cpu_us / steps,
          cpu_us / seconds / 1e3,          us / seconds / 1e3, w.telemetry().x};
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const int iterations = argc > 2 ? std::atoi(argv[2]) : 10;
  hannibal::scenario::TerrainFeature rocks;
  rocks.type = hannibal::scenario::TerrainType::rocks;
  rocks.x = 0.3;
  rocks.length = 2.0;
  rocks.width = 1.0;
  rocks.density = 20.0;
  rocks.max_height = 0.02;
  const std::vector<hannibal::scenario::TerrainFeature> flat;
  const std::vector<hannibal::scenario::TerrainFeature> rocky{rocks};
  const double default_step_ms = hannibal::scenario::PhysicsConfig{}.step_ms;
  std::printf("bench_physics: %.1f sim s per case, 10 ms tick, %g ms step, %d solver iterations\n",
              seconds, default_step_ms, iterations);
  std::printf("%-22s %10s %10s %14s %10s %12s\n", "case", "us/tick", "us/step", "cpu_us/step",
              "x_end_m", "realtime_x");
  struct Case {
    const char* name;
    bool walk;
    const std::vector<hannibal::scenario::TerrainFeature>* terrain;
  };
  for (const Case& c : {Case{"stand_flat", false, &flat}, Case{"walk_tripod_flat", true, &flat},
                        Case{"walk_tripod_rocks", true, &rocky}}) {
    const Result r = run(c.walk, *c.terrain, seconds, iterations, default_step_ms);
    std::printf("%-22s %10.1f %10.1f %14.1f %10.3f %12.1f\n", c.name, r.us_per_tick, r.us_per_step,
                r.cpu_us_per_step, r.distance, 1e4 / r.us_per_tick);
  }
  std::printf("physics ms per simulated second, walk_tripod_flat, %d solver iterations:\n",
              iterations);
  for (const double step_ms : {1.0, 2.0, 5.0}) {
    const Result r = run(true, flat, seconds, iterations, step_ms);
    std::printf("ms_per_sim_s step_ms=%g wall=%.1f cpu=%.1f x_end_m=%.3f\n", step_ms,
                r.wall_ms_per_sim_s, r.cpu_ms_per_sim_s, r.distance);
  }
  return 0;
}
