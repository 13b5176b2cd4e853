// libFuzzer target: the checks of every sample that crosses a process boundary
// (cluster/sample_checks.hpp), of run-time faults (cluster/control.hpp) and of status
// heartbeats. The input is
// raw bytes poured into the DDS sample structs, as a hostile participant could send them
// (enums outside their range and booleans other than 0/1 included). Nothing may crash or
// hit undefined behaviour, and whatever a check accepts must hold what the receiver relies
// on: finite values on the channel's grid, a tick of the run, a frame from a node to the
// receiver with a status a receiver gets.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/model/sensor_scale.hpp"

namespace {

namespace cl = hannibal::cluster;
namespace md = hannibal::model;
using cl::SampleFault;

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "sample check let through: %s\n", what);
  std::abort();
}

// A struct of the wire type filled with the next bytes of the input (as the deserializer
// would leave it for a hostile writer: every byte chosen by the sender).
template <typename Sample>
Sample raw(FuzzedDataProvider& in) {
  static_assert(std::is_trivially_copyable_v<Sample>);
  Sample s{};
  const std::vector<std::uint8_t> bytes = in.ConsumeBytes<std::uint8_t>(sizeof(Sample));
  if (!bytes.empty()) std::memcpy(&s, bytes.data(), bytes.size());
  return s;
}

// Mostly plausible values with hostile ones mixed in, so the checks' accept paths run too.
double value(FuzzedDataProvider& in, double typical) {
  switch (in.ConsumeIntegralInRange(0, 7)) {
    case 0: return std::nan("");
    case 1: return HUGE_VAL;
    case 2: return in.ConsumeFloatingPoint<double>();
    default: return in.ConsumeFloatingPointInRange(-typical, typical);
  }
}

void within(double v, double lsb, const char* what) {
  if (!std::isfinite(v) || std::abs(v) > md::sensor_scale::full_scale(lsb)) broken(what);
}

void tick_within(std::uint32_t tick, const cl::TickRange& r, const char* what) {
  if (tick > r.last_tick) broken(what);
}

void leg_sensors(FuzzedDataProvider& in, const cl::TickRange& r) {
  auto f = raw<hannibal_msg_LegSensorFrame>(in);
  if (in.ConsumeBool()) {  // a frame that is almost right
    f.node = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
    f.tick = in.ConsumeIntegralInRange<std::uint32_t>(0, r.last_tick + 2);
    f.sim_time = f.tick * r.tick_s + value(in, r.tick_s);
    for (double& a : f.joint_angle) a = value(in, 4.0);
    f.load_vertical = value(in, 400.0);
    f.force_horizontal = value(in, 400.0);
    f.ankle = value(in, 0.04);
  }
  const auto node = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  if (cl::check_sensor_frame(f, node, r) != SampleFault::none) return;
  if (f.node != node || !md::is_leg_node(node)) broken("a leg frame for another node");
  tick_within(f.tick, r, "a leg frame after the run");
  namespace sc = md::sensor_scale;
  within(f.joint_angle[0], sc::kAngle, "a lift angle off the grid");
  within(f.joint_angle[1], sc::kAngle, "a swing angle off the grid");
  within(f.joint_angle[2], sc::kExtension, "an extension off the grid");
  within(f.load_vertical, sc::kForce, "a load off the grid");
  within(f.force_horizontal, sc::kForce, "a horizontal force off the grid");
  within(f.ankle, sc::kAnkle, "an ankle reading off the grid");
}

void body_sensors(FuzzedDataProvider& in, const cl::TickRange& r) {
  auto f = raw<hannibal_msg_BodySensorFrame>(in);
  if (in.ConsumeBool()) {
    f.tick = in.ConsumeIntegralInRange<std::uint32_t>(0, r.last_tick + 2);
    f.sim_time = f.tick * r.tick_s;
    f.pitch = value(in, 4.0);
    f.roll = value(in, 4.0);
    f.spine = value(in, 4.0);
  }
  if (cl::check_sensor_frame(f, md::kBodyNode, r) != SampleFault::none) return;
  tick_within(f.tick, r, "a body frame after the run");
  within(f.pitch, md::sensor_scale::kAngle, "a pitch off the grid");
  within(f.roll, md::sensor_scale::kAngle, "a roll off the grid");
  within(f.spine, md::sensor_scale::kAngle, "a spine angle off the grid");
}

void delivery(FuzzedDataProvider& in, const cl::TickRange& r) {
  const auto receiver = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  hannibal_msg_BusDeliveryBatch b{};
  b.node = in.ConsumeBool() ? receiver : in.ConsumeIntegral<std::uint8_t>();
  b.tick = in.ConsumeIntegral<std::uint32_t>();
  if (cl::check_delivery_batch(b, receiver, r) == SampleFault::none) {
    if (b.node != receiver || !md::is_node(receiver)) broken("a batch for another node");
    tick_within(b.tick, r, "a batch after the run");
  }
  for (int i = in.ConsumeIntegralInRange(0, 8); i > 0; --i) {
    auto f = raw<hannibal_msg_BusFrame>(in);
    if (in.ConsumeBool()) {
      f.src = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
      f.dst = in.ConsumeBool() ? md::kBroadcastNode : in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
      const int status = in.ConsumeIntegralInRange(-1, 6);
      std::memcpy(&f.status, &status, sizeof f.status);
    }
    SampleFault why = SampleFault::none;
    const auto frame = cl::delivered_frame(f, receiver, why);
    if (!frame) {
      if (why == SampleFault::none) broken("a refused frame without a reason");
      continue;
    }
    if (!md::is_node(frame->src)) broken("a frame from a non-node");
    if (frame->status == md::FrameStatus::queued ||
        !(md::carries_data(frame->status) || frame->status == md::FrameStatus::nacked))
      broken("a status a receiver never gets");
    const bool to_receiver = frame->status == md::FrameStatus::nacked
                                 ? frame->src == receiver
                                 : (frame->dst == receiver || frame->dst == md::kBroadcastNode);
    if (!to_receiver) broken("a frame for someone else");
    if (frame->wire > 0xFF) broken("a wire id that is not one byte");
  }
}

void commands(FuzzedDataProvider& in, const cl::TickRange& r) {
  auto c = raw<hannibal_msg_LegCommand>(in);
  const auto node = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  if (cl::check_command(c, node, r) == SampleFault::none) {
    if (c.node != node || !md::is_leg_node(node)) broken("a command for another node");
    tick_within(c.tick, r, "a command after the run");
    for (std::size_t j = 0; j < 3; ++j) {
      if (!std::isfinite(c.target[j]) || !std::isfinite(c.max_velocity[j]) ||
          !std::isfinite(c.max_force[j]))
        broken("a command that is not finite");
    }
    if (c.report_tick > c.tick) broken("a command naming a later report");
  }
  auto b = raw<hannibal_msg_BodyCommand>(in);
  if (cl::check_command(b, r) == SampleFault::none) {
    tick_within(b.tick, r, "a body command after the run");
    if (!std::isfinite(b.spine_target) || !std::isfinite(b.spine_max_velocity) ||
        !std::isfinite(b.spine_max_force))
      broken("a body command that is not finite");
    if (b.report_tick > b.tick) broken("a body command naming a later report");
  }
  auto rep = raw<hannibal_msg_ControllerReport>(in);
  const auto reporter = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  if (cl::check_report(rep, reporter, r) == SampleFault::none) {
    if (rep.node != reporter || !md::is_node(reporter)) broken("a report from another node");
    tick_within(rep.tick, r, "a report after the run");
    unsigned char recovery = 0;
    std::memcpy(&recovery, &rep.recovery, 1);
    if (rep.clock < 0 || rep.clock > cl::kMaxClock || recovery > 1 || rep.stages_per_period < 0 ||
        rep.stages_per_period > cl::kMaxClock)
      broken("a report out of range");
  }
  hannibal_msg_BusTransmitBatch t{};
  t.node = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  t.tick = in.ConsumeIntegralInRange<std::uint32_t>(0, r.last_tick + 2);
  t.sim_time = t.tick * r.tick_s + value(in, r.tick_s);
  const auto sender = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  if (cl::check_transmit_batch(t, sender, r) == SampleFault::none) {
    if (t.node != sender || !md::is_node(sender)) broken("a transmit batch from another node");
    tick_within(t.tick, r, "a transmit batch after the run");
  }
}

// A RunControl sample: the string field points into our own buffer, NUL-terminated.
void control(FuzzedDataProvider& in) {
  auto c = raw<hannibal_msg_RunControl>(in);
  const std::string text = in.ConsumeRandomLengthString(80);
  std::vector<char> buffer(text.begin(), text.end());
  buffer.resize(65, '\0');
  buffer.back() = '\0';
  std::memcpy(c.text, buffer.data(), sizeof c.text);
  (void)cl::physics_fault(c);
  (void)cl::bus_fault(c);
  if (const auto e = cl::node_exit(c)) {
    if (!md::is_node(e->node) || !std::isfinite(e->wall_time) || e->detail.size() >= sizeof c.text)
      broken("a node exit for no controller, at no time, or with an unterminated text");
  }
  SampleFault why = SampleFault::none;
  if (const auto d = cl::drive_setting(c, why)) {
    const int set =
        (d->change.gait ? 1 : 0) + (d->change.turn ? 1 : 0) + (d->change.direction ? 1 : 0);
    if (set != 1 || (d->change.turn && !(std::abs(*d->change.turn) <= 1.0)) ||
        !cl::is_drive_source(d->source_name()))
      broken("a drive setting with other than one change, a turn out of range or no sender");
  } else if (why == SampleFault::none) {
    broken("a drive sample refused without a reason");
  }
  const auto status = raw<hannibal_msg_Status>(in);
  if (const auto health = cl::health_of(status)) {
    if (*health != hannibal_msg_HEALTH_READY && *health != hannibal_msg_HEALTH_RUNNING &&
        *health != hannibal_msg_HEALTH_DONE && *health != hannibal_msg_HEALTH_FAILED)
      broken("a health outside the enum");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const cl::TickRange r{.last_tick = in.ConsumeIntegralInRange<std::uint32_t>(0, 100000),
                        .tick_s = in.ConsumeBool() ? 0.01 : 0.005};
  while (in.remaining_bytes() > 0) {
    switch (in.ConsumeIntegralInRange(0, 4)) {
      case 0: leg_sensors(in, r); break;
      case 1: body_sensors(in, r); break;
      case 2: delivery(in, r); break;
      case 3: commands(in, r); break;
      default: control(in); break;
    }
  }
  return 0;
}
