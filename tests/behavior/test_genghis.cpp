// Genghis's leg (paper §5.5) driven by a scripted plant: the cyclic motion the paper
// describes, with exact timing from the suppressor and inhibitor periods.
#include <gtest/gtest.h>

#include "genghis_run.hpp"

using namespace genghis;

namespace {

constexpr int kTicks = 600;

hb::Network build_central() {
  static const Types types = make_types();
  hb::NetworkBuilder b;
  declare(b, types, /*distributed=*/false);
  return b.build();
}

// Tick (1-based) at which leg `leg` is told to lift for the n-th time: group A at 1, 101,
// 201, ...; group B at 51, 151, ... (the Walk machine's 0.5 s stage timer).
int lift_tick(const std::string& leg, int n) {
  return (tripod_group_a(leg) ? 1 : 51) + 100 * n;
}

}  // namespace

TEST(Genghis, HasThePapersThirtyTwoAfsms) {
  const auto net = build_central();
  EXPECT_EQ(net.afsm_count(),
            32U);  // §5.5: "Basic walking on flat terrain is implemented by 32 AFSMs"
  const auto by_beh = net.afsm_count_by_behavior();
  EXPECT_EQ(by_beh.at("central"), 2U);
  for (const auto& leg : kLegs) EXPECT_EQ(by_beh.at(leg), 5U) << leg;
  EXPECT_EQ(net.afsm_count_by_layer().at("walk"), 32U);
}

TEST(Genghis, LiftIsHeldExactlyForTheSuppressionPeriod) {
  const auto net = build_central();
  const auto trace = run_central(net, kTicks);
  for (const auto& leg : kLegs) {
    for (int k = 1; k <= kTicks; ++k) {
      bool up = false;
      for (int n = 0; n < 7; ++n) {
        const int t0 = lift_tick(leg, n);
        up = up || (k >= t0 && k < t0 + 30);  // 0.3 s of suppression = 30 ticks
      }
      const auto [beta, rcv] = trace[static_cast<std::size_t>(k - 1)].at(leg + "/beta_motor");
      ASSERT_EQ(beta, up ? kUp : kDown) << leg << " tick " << k;
    }
  }
}

TEST(Genghis, LegSwingsForwardWhenLiftedAndPropelsOnlyOnTheGround) {
  const auto net = build_central();
  const auto trace = run_central(net, kTicks);
  for (const auto& leg : kLegs) {
    int last_lifted = -1000;
    for (int k = 2; k <= kTicks; ++k) {
      const auto& now = trace[static_cast<std::size_t>(k - 1)];
      const auto& before = trace[static_cast<std::size_t>(k - 2)];
      const bool lifted = now.at(leg + "/alpha_advance.beta").first >= kLiftedThreshold;
      const hb::Value alpha = now.at(leg + "/alpha_motor").first;
      const hb::Value prev = before.at(leg + "/alpha_motor").first;
      if (lifted) {
        last_lifted = k;
        ASSERT_EQ(alpha, kAep) << leg << " tick " << k << ": a lifted leg is swung to the AEP";
      } else if (k - last_lifted < 5) {
        // Alpha Balance is inhibited for 0.05 s after the last lifted tick
        ASSERT_EQ(alpha, prev) << leg << " tick " << k << ": no propulsion while inhibited";
      } else {
        ASSERT_EQ(alpha, std::max<int>(kPep, prev + kBalanceStep))
            << leg << " tick " << k << ": stance";
      }
    }
  }
}

TEST(Genghis, MotionIsCyclicAndTripodPhased) {
  const auto net = build_central();
  const auto trace = run_central(net, kTicks);
  for (const auto& leg : kLegs)
    for (int k = 201; k <= 500; ++k)
      for (const char* act : {"/alpha_motor", "/beta_motor"})
        ASSERT_EQ(trace[static_cast<std::size_t>(k - 1)].at(leg + act),
                  trace[static_cast<std::size_t>(k + 99)].at(leg + act))
            << leg << act << " tick " << k;
  // contralateral legs half a period apart: L1 lifted while R1 is down and vice versa
  for (int k = 201; k <= 300; ++k) {
    const bool l1 = trace[static_cast<std::size_t>(k - 1)].at("L1/beta_motor").first == kUp;
    const bool r1 = trace[static_cast<std::size_t>(k - 1)].at("R1/beta_motor").first == kUp;
    EXPECT_FALSE(l1 && r1) << "tick " << k;
    EXPECT_EQ(trace[static_cast<std::size_t>(k - 1)].at("L1/beta_motor"),
              trace[static_cast<std::size_t>(k + 49)].at("R1/beta_motor"));
  }
  // one full steady cycle of a group-A leg: swing to AEP, hold through the inhibition, then
  // one step of propulsion per tick
  const auto at = [&](int k) {
    return trace[static_cast<std::size_t>(k - 1)].at("L1/alpha_motor").first;
  };
  EXPECT_EQ(at(201), kAep - 65);  // just before the foot leaves the ground
  for (int k = 202; k <= 236; ++k) EXPECT_EQ(at(k), kAep) << k;
  for (int k = 237; k <= 301; ++k) EXPECT_EQ(at(k), kAep - (k - 236)) << k;
}

TEST(Genghis, SuppressorsAndInhibitorsAreExercised) {
  const auto net = build_central();
  hb::Context ctx;
  (void)run_central(net, 300, &ctx);
  EXPECT_GT(ctx.totals().suppressed, 0U);
  EXPECT_GT(ctx.totals().inhibited, 0U);
  EXPECT_EQ(ctx.totals().faults, 0U);
  EXPECT_EQ(net.active_behaviors(ctx).size(), 7U);
}
