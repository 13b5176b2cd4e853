// telemetry.csv as the physics writes it: the original columns first and unchanged, then
// each foot's world position and each joint's measured angle, and those numbers are the
// robot's: a standing foot rests on the ground beside its hip, a lift command shows in
// the leg's lift column and raises its foot.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "hannibal/physics_server/telemetry_csv.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;
namespace fs = std::filesystem;

namespace {

constexpr double kTick = 0.01;

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::map<std::string, std::size_t> column;
  double at(std::size_t row, const std::string& name) const {
    const auto it = column.find(name);
    if (it == column.end()) {
      ADD_FAILURE() << "no column " << name;
      return std::nan("");
    }
    return rows.at(row).at(it->second);
  }
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) out.push_back(cell);
  return out;
}

Csv read(const fs::path& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  csv.header = split(line);
  for (std::size_t i = 0; i < csv.header.size(); ++i) csv.column[csv.header[i]] = i;
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const std::string& cell : split(line)) row.push_back(std::strtod(cell.c_str(), nullptr));
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

std::string leg(int i) {
  return std::string(hm::kLegNames[static_cast<std::size_t>(i)]);
}

// The columns as docs/contracts.md §6.4 lists them, in order.
std::vector<std::string> contract_columns() {
  std::vector<std::string> c = {"t", "x", "y", "z", "roll", "pitch", "yaw"};
  for (int i = 0; i < hm::kNumLegs; ++i) {
    for (const char* s : {"_phase", "_recovery", "_contact"}) c.push_back(leg(i) + s);
  }
  c.insert(c.end(), {"M", "present_mask"});
  for (int i = 0; i < hm::kNumLegs; ++i) {
    for (const char* s : {"_foot_x", "_foot_y", "_foot_z"}) c.push_back(leg(i) + s);
  }
  for (int i = 0; i < hm::kNumLegs; ++i) {
    for (const char* s : {"_lift", "_swing", "_ext"}) c.push_back(leg(i) + s);
  }
  c.emplace_back("spine");
  for (int i = 0; i < hm::kNumLegs; ++i) c.push_back(leg(i) + "_behaviours");
  c.emplace_back("body_behaviours");
  return c;
}

}  // namespace

TEST(TelemetryCsv, FeetAndJointsAreTheRobots) {
  const hm::RobotModel& m = hm::kHannibal;
  const fs::path path = fs::path(::testing::TempDir()) / "telemetry_feet_joints.csv";
  hp::World w(m, {}, {}, 1);
  constexpr int kStandTicks = 100;  // settled by then
  constexpr int kLiftTicks = 50;
  constexpr int kLeg = 0;          // L1
  constexpr double kLiftBy = 0.3;  // rad: the foot rises by about 3 cm
  hm::LegJoints raised = hm::standing_joints(m, kLeg);
  raised[static_cast<std::size_t>(hm::Joint::lift)] += kLiftBy;
  hm::Vec3 last_foot;
  hm::LegJoints last_joints{};
  {
    hp::TelemetryCsv csv(path);
    for (int k = 0; k <= kStandTicks + kLiftTicks; ++k) {
      if (k == kStandTicks + 1) {
        ASSERT_EQ(w.set_leg_command(kLeg, hp::full_power_command(m, raised)),
                  hp::CommandStatus::accepted);
      }
      if (k > 0) w.step_tick(kTick);
      csv.write(k * kTick, w.telemetry(), hp::ControllerState{});
    }
    last_foot = w.foot_position(kLeg);
    last_joints = w.joint_positions(kLeg);
  }
  const Csv csv = read(path);
  ASSERT_EQ(csv.header, contract_columns());
  ASSERT_EQ(csv.rows.size(), static_cast<std::size_t>(kStandTicks + kLiftTicks + 1));
  for (const auto& row : csv.rows) ASSERT_EQ(row.size(), csv.header.size());

  // Standing: every foot rests on the ground (its centre one radius up), straight out
  // sideways from its hip at the nominal reach, with the standing joints.
  const std::size_t stand = kStandTicks;
  const double bx = csv.at(stand, "x");
  const double by = csv.at(stand, "y");
  for (int i = 0; i < hm::kNumLegs; ++i) {
    const hm::Vec3 hip = m.hip_position(i);
    const double s = hm::side_sign(i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_foot_z"), m.foot_radius(), 1.5e-3) << leg(i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_foot_x"), bx + hip.x, 5e-3) << leg(i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_foot_y"), by + hip.y + s * m.foot_reach, 5e-3) << leg(i);
    const hm::LegJoints q = hm::standing_joints(m, i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_lift"), q[0], 0.02) << leg(i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_swing"), q[1], 0.02) << leg(i);
    EXPECT_NEAR(csv.at(stand, leg(i) + "_ext"), q[2], 5e-3) << leg(i);
  }
  EXPECT_NEAR(csv.at(stand, "spine"), 0.0, 0.01);

  // The lift command shows in L1_lift and raises L1's foot; the other feet stay down.
  const std::size_t end = csv.rows.size() - 1;
  const double lift0 = csv.at(stand, "L1_lift");
  EXPECT_NEAR(csv.at(end, "L1_lift"), raised[0], 0.02);
  EXPECT_GT(csv.at(end, "L1_lift"), lift0 + 0.8 * kLiftBy);
  EXPECT_GT(csv.at(end, "L1_foot_z"), m.foot_radius() + 0.015);
  for (int i = 1; i < hm::kNumLegs; ++i)
    EXPECT_LT(csv.at(end, leg(i) + "_foot_z"), m.foot_radius() + 5e-3) << leg(i);

  // And the file holds exactly what the World reports (%.9g).
  EXPECT_NEAR(csv.at(end, "L1_foot_x"), last_foot.x, 1e-8);
  EXPECT_NEAR(csv.at(end, "L1_foot_y"), last_foot.y, 1e-8);
  EXPECT_NEAR(csv.at(end, "L1_foot_z"), last_foot.z, 1e-8);
  EXPECT_NEAR(csv.at(end, "L1_lift"), last_joints[0], 1e-8);
  EXPECT_NEAR(csv.at(end, "L1_swing"), last_joints[1], 1e-8);
  EXPECT_NEAR(csv.at(end, "L1_ext"), last_joints[2], 1e-8);
  fs::remove(path);
}
