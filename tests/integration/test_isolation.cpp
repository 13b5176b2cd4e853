// Two runs of the same scenario and seed at the same time: each on its own DDS domain, and
// (lockstep is deterministic) byte-identical telemetry.
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

TEST(LaunchIsolation, ConcurrentRunsOfSameSeedAreIdenticalAndSeparate) {
  const fs::path dir = test_dir();
  const fs::path run_a = dir / "a";
  const fs::path run_b = dir / "b";
  const std::vector<std::string> common = {"launch",     test_scenario("tripod_6s.yaml").string(),
                                           "--seed",     "3",
                                           "--no-plots", "--no-progress",
                                           "--out"};
  auto args = [&](const fs::path& out) {
    auto a = common;
    a.push_back(out.string());
    return a;
  };
  Child a = spawn_hannibal(args(run_a), dir / "a");
  Child b = spawn_hannibal(args(run_b), dir / "b");
  // Both clusters really run side by side.
  const bool overlapped = eventually(
      [&] {
        return processes_using(run_a, a.pid).size() == 9 &&
               processes_using(run_b, b.pid).size() == 9;
      },
      30s);
  const Result ra = wait_child(a, 90s);
  const Result rb = wait_child(b, 90s);
  ASSERT_FALSE(ra.timed_out) << ra.transcript();
  ASSERT_FALSE(rb.timed_out) << rb.transcript();
  EXPECT_TRUE(overlapped) << "the two clusters never ran at the same time";
  EXPECT_EQ(ra.exit_code, 0) << ra.transcript();
  EXPECT_EQ(rb.exit_code, 0) << rb.transcript();

  const json sa = read_json(run_a / "summary.json");
  const json sb = read_json(run_b / "summary.json");
  ASSERT_TRUE(sa.is_object() && sb.is_object());
  EXPECT_EQ(sa.value("complete", false), true);
  EXPECT_EQ(sb.value("complete", false), true);
  EXPECT_EQ(sa.value("seed", -1), 3);
  ASSERT_TRUE(sa["domain_id"].is_number_integer() && sb["domain_id"].is_number_integer());
  EXPECT_NE(sa["domain_id"].get<int>(), sb["domain_id"].get<int>())
      << "both runs used one DDS domain";

  const std::string ta = read_file(run_a / "telemetry.csv");
  const std::string tb = read_file(run_b / "telemetry.csv");
  EXPECT_EQ(read_csv(run_a / "telemetry.csv").rows.size(), 601u);
  ASSERT_FALSE(ta.empty());
  EXPECT_TRUE(ta == tb) << "telemetry.csv differs between two runs of the same scenario and seed ("
                        << ta.size() << " vs " << tb.size() << " bytes)";
  // Had one run heard the other, each bus would carry both clusters' frames.
  EXPECT_EQ(sa["bus"].value("frames", -1), sb["bus"].value("frames", -2));
  EXPECT_TRUE(read_file(run_a / "bus.csv") == read_file(run_b / "bus.csv")) << "bus.csv differs";
  EXPECT_TRUE(processes_using(run_a).empty() && processes_using(run_b).empty());
}

}  // namespace
}  // namespace hannibal::integration
