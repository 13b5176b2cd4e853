// Wiring errors are WiringError exceptions whose message names what is wrong.
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/behavior/behavior.hpp"

namespace hb = hannibal::behavior;

namespace {

std::shared_ptr<hb::AfsmType> two_port(const std::string& name, const std::string& in_type = "",
                                       const std::string& out_type = "") {
  auto t = std::make_shared<hb::AfsmType>(name);
  const auto in = t->input("in", {.type = in_type});
  const auto out = t->output("out", {.type = out_type});
  t->whenever(hb::When::received(in), [=](hb::Api& a) { a.output(out, a.read(in)); });
  return t;
}

/// Expects build() (after `setup`) to throw a WiringError mentioning every word of `needles`.
void expect_error(const std::function<void(hb::NetworkBuilder&)>& setup,
                  const std::vector<std::string>& needles, const hb::BuildOptions& opts = {}) {
  hb::NetworkBuilder b;
  try {
    setup(b);
    (void)b.build(opts);
    ADD_FAILURE() << "no WiringError; expected one mentioning " << needles.front();
  } catch (const hb::WiringError& e) {
    const std::string msg = e.what();
    for (const auto& n : needles)
      EXPECT_NE(msg.find(n), std::string::npos) << "message: " << msg << "\nmissing: " << n;
  }
}

}  // namespace

TEST(WiringErrors, IsARuntimeError) {
  static_assert(std::is_base_of_v<std::runtime_error, hb::WiringError>);
  hb::NetworkBuilder b;
  b.connect("x", "y");
  EXPECT_THROW((void)b.build(), std::runtime_error);
}

TEST(WiringErrors, UnknownNames) {
  auto t = two_port("t");
  expect_error([&](auto& b) { b.afsm("a", t).connect("a.out", "nobody.in"); },
               {"'nobody.in'", "unknown"});
  expect_error([&](auto& b) { b.afsm("a", t).connect("ghost", "a.in"); }, {"'ghost'", "unknown"});
  expect_error([&](auto& b) { b.afsm("a", t).afsm("b", t).connect("a.out", "b.inn"); },
               {"'b'", "'inn'", "its ports are: in, out"});
  expect_error([&](auto& b) { b.afsm("a", t, {.behavior = "walking"}); },
               {"'a'", "unknown behaviour", "'walking'"});
  expect_error([&](auto& b) { b.afsm("a", t, {.params = {{"gain", 2}}}); }, {"'a'", "'gain'"});
  expect_error([&](auto& b) { b.afsm("a", t).suppressor("S", "a.nope", hb::seconds(1)); },
               {"'a'", "'nope'"});
  expect_error([&](auto& b) { b.afsm("a", t).suppressor("S", "nothing", hb::seconds(1)); },
               {"'S'", "'nothing'"});
  expect_error([&](auto& b) { b.afsm("a", t).inhibitor("I", "nothing.out", hb::seconds(1)); },
               {"'I'", "'nothing.out'"});
  expect_error([&](auto& b) { b.afsm("a", t, {.host = "leg_L1"}); },
               {"unknown host", "'leg_R9'", "leg_L1"}, {.hosts = {"leg_R9"}});
}

TEST(WiringErrors, DuplicateNames) {
  auto t = two_port("t");
  expect_error([&](auto& b) { b.afsm("x", t).sensor("x"); },
               {"duplicate name", "'x'", "AFSM", "sensor"});
  expect_error([&](auto& b) { b.afsm("x", t).afsm("x", t); }, {"duplicate name", "'x'"});
  expect_error([&](auto& b) { b.afsm("a", t).suppressor("a", "a.in", hb::seconds(1)); },
               {"'a'", "suppressor"});
  expect_error([&](auto& b) { b.afsm("a", t).afsm("b", two_port("t")); },
               {"two different AFSM types", "'t'"});
  expect_error([&](auto& b) { b.afsm("a b", t); }, {"'a b'", "whitespace"});
  expect_error([&](auto& b) { b.afsm("a", t).actuator("a.in"); },
               {"ambiguous name", "'a.in'", "actuator", "'a'"});
  EXPECT_THROW(
      {
        hb::AfsmType ty("dup");
        (void)ty.input("p");
        (void)ty.output("p");
      },
      hb::WiringError);
}

TEST(WiringErrors, DoubleDrivers) {
  auto t = two_port("t");
  expect_error(
      [&](auto& b) {
        b.afsm("a", t).afsm("b", t).afsm("c", t).connect("a.out", "c.in").connect("b.out", "c.in");
      },
      {"double driver", "'c.in'", "'a.out'", "'b.out'"});
  expect_error(
      [&](auto& b) {
        b.sensor("s1").sensor("s2").actuator("m").connect("s1", "m").connect("s2", "m");
      },
      {"double driver", "'m'", "'s1'", "'s2'"});
  expect_error(
      [&](auto& b) {
        b.afsm("a", t).afsm("c", t).connect("a.out", "c.in").connect("a.out", "c.in");
      },
      {"duplicate connection", "'a.out'", "'c.in'"});
  expect_error(
      [&](auto& b) {
        b.afsm("a", t)
            .suppressor("S1", "a.in", hb::seconds(1))
            .suppressor("S2", "a.in", hb::seconds(1));
      },
      {"two suppressors", "'a.in'", "'S1'", "'S2'"});
  // allowed when declared, and suppressor wires are not drivers
  auto shared = std::make_shared<hb::AfsmType>("shared");
  (void)shared->input("in", {.allow_multiple_drivers = true});
  hb::NetworkBuilder ok;
  ok.afsm("a", t).afsm("b", t).afsm("c", shared).afsm("d", t);
  ok.connect("a.out", "c.in").connect("b.out", "c.in");
  ok.suppressor("S", "d.in", hb::seconds(1)).connect("a.out", "d.in").connect("b.out", "S");
  EXPECT_NO_THROW((void)ok.build());
}

TEST(WiringErrors, TypeMismatches) {
  auto angle = two_port("angle_t", "angle", "angle");
  auto clock = two_port("clock_t", "clock", "clock");
  auto t = two_port("t");
  expect_error([&](auto& b) { b.afsm("a", angle).afsm("c", clock).connect("a.out", "c.in"); },
               {"type mismatch", "'a.out'", "'angle'", "'c.in'", "'clock'"});
  expect_error([&](auto& b) { b.afsm("a", t).afsm("c", t).connect("a.in", "c.in"); },
               {"type mismatch", "'a.in'", "input port"});
  expect_error([&](auto& b) { b.afsm("a", t).afsm("c", t).connect("a.out", "c.out"); },
               {"type mismatch", "'c.out'", "output port"});
  expect_error([&](auto& b) { b.afsm("a", t).afsm("c", t).connect("a.out", "c"); },
               {"'c'", "is an AFSM", "in"});
  expect_error([&](auto& b) { b.afsm("a", t).suppressor("S", "a.out", hb::seconds(1)); },
               {"type mismatch", "'S'", "'a.out'", "output port"});
  expect_error([&](auto& b) { b.afsm("a", t).inhibitor("I", "a.in", hb::seconds(1)); },
               {"type mismatch", "'I'", "'a.in'", "input port"});
  expect_error(
      [&](auto& b) {
        b.afsm("a", angle)
            .afsm("c", clock)
            .suppressor("S", "c.in", hb::seconds(1))
            .connect("a.out", "S");
      },
      {"type mismatch", "'angle'", "'clock'"});
  expect_error(
      [&](auto& b) {
        b.sensor("s", {.type = "force"}).actuator("m", {.type = "angle"}).connect("s", "m");
      },
      {"'force'", "'angle'"});
}

TEST(WiringErrors, BehavioursAndHosts) {
  auto t = two_port("t");
  expect_error(
      [&](auto& b) {
        b.behavior("B")
            .afsm("a", t, {.host = "leg_L1", .behavior = "B"})
            .afsm("c", t, {.host = "leg_R1", .behavior = "B"});
      },
      {"'B'", "spans hosts", "'a'", "'leg_L1'", "'c'", "'leg_R1'"});
  expect_error([&](auto& b) { b.behavior("empty").sensor("s").connect("s", "empty"); },
               {"'empty'", "no AFSMs"});
  expect_error(
      [&](auto& b) { b.behavior("B", {.activation = {.received_min = 5, .received_max = -5}}); },
      {"'B'", "range"});
  expect_error(
      [&](auto& b) {
        b.afsm("a", t)
            .suppressor("S1", "S2", hb::seconds(1))
            .suppressor("S2", "S1", hb::seconds(1));
      },
      {"does not reach any register"});
}
