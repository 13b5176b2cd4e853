// The README example: Leg Down, Beta Pos and a suppressor that lifts the leg for 0.3 s.
#include <cstdio>

#include <hannibal/behavior/behavior.hpp>
namespace hb = hannibal::behavior;

int main() {
  auto beta_pos =
      std::make_shared<hb::AfsmType>("beta_pos");  // forwards a position to the lift motor
  const auto pos = beta_pos->input("pos");
  const auto cmd = beta_pos->output("cmd");
  beta_pos->whenever(hb::When::received(pos), [=](hb::Api& a) { a.output(cmd, a.read(pos)); });
  auto leg_down = std::make_shared<hb::AfsmType>("leg_down");  // "put the leg down", every tick
  const auto down = leg_down->output("down");
  leg_down->every_tick().whenever(hb::When::always(), [=](hb::Api& a) { a.output(down, 0); });

  hb::NetworkBuilder b;
  b.behavior("leg", {.layer = "walk"});
  b.afsm("leg_down", leg_down, {.behavior = "leg"}).afsm("beta_pos", beta_pos, {.behavior = "leg"});
  b.sensor("lift").actuator("lift_motor");
  b.suppressor("S", "beta_pos.pos", hb::seconds(0.3));  // a lift message overrides "down" for 0.3 s
  b.connect("leg_down.down", "beta_pos.pos")
      .connect("lift", "S")
      .connect("beta_pos.cmd", "lift_motor");
  const hb::Network net = b.build();

  hb::Context ctx = net.make_context();
  const hb::SensorInput lift[] = {{net.sensor("lift"), 100}};
  for (int k = 1; k <= 40; ++k) {
    net.step(ctx, 0.01, {.sensors = k == 5 ? std::span(lift) : std::span<const hb::SensorInput>{}});
    std::printf("t=%.2f lift_motor=%d\n", 0.01 * k, ctx.value(net.reg("lift_motor")));
  }
}
