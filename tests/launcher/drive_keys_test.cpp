// `hannibal drive`'s keys (launcher/drive.hpp): each key's request, the turn the arrow and
// a/d keys steer (clamped to [-1, 1]), and a help line that names every key.
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/launcher/drive.hpp"

namespace hl = hannibal::launcher;

TEST(DriveKeys, EachKeySendsItsRequest) {
  // Written out here, not read from the table: the table is what is under test.
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"1", "gait=tripod"},       {"2", "gait=ripple"}, {"3", "gait=slow_wave"},
      {"0", "gait=stand"},        {" ", "gait=stand"},  {"f", "direction=forward"},
      {"b", "direction=backward"}};
  for (const auto& [key, request] : expected) {
    int turn = 3;
    EXPECT_EQ(hl::drive_request_of_key(key, turn), request) << "key '" << key << "'";
    EXPECT_EQ(turn, 3) << "key '" << key << "' changed the turn";
  }
  for (const std::string key : {"x", "q", "", "\x1b", "\x1b[A", "\x1b[B", "11", "A"}) {
    int turn = 0;
    EXPECT_EQ(hl::drive_request_of_key(key, turn), "") << "key '" << key << "'";
    EXPECT_EQ(turn, 0);
  }
}

TEST(DriveKeys, ArrowsAndADSteerInTenthsWithinPlusMinusOne) {
  int turn = 0;
  EXPECT_EQ(hl::drive_request_of_key("a", turn), "turn=0.1");  // positive turns left
  EXPECT_EQ(hl::drive_request_of_key(hl::kArrowLeft, turn), "turn=0.2");
  EXPECT_EQ(hl::drive_request_of_key("d", turn), "turn=0.1");
  EXPECT_EQ(hl::drive_request_of_key(hl::kArrowRight, turn), "turn=0.0");
  EXPECT_EQ(hl::drive_request_of_key("d", turn), "turn=-0.1");
  EXPECT_EQ(turn, -1);
  for (int i = 0; i < 12; ++i) (void)hl::drive_request_of_key("\x1b[C", turn);
  EXPECT_EQ(turn, -10);
  EXPECT_EQ(hl::drive_request_of_key("d", turn), "turn=-1.0");
  for (int i = 0; i < 25; ++i) (void)hl::drive_request_of_key("\x1b[D", turn);
  EXPECT_EQ(hl::drive_request_of_key("a", turn), "turn=1.0");
  EXPECT_EQ(turn, 10);
}

TEST(DriveKeys, TheHelpLineNamesEveryKey) {
  const std::string help = hl::drive_help_line();
  EXPECT_EQ(help.rfind("keys: ", 0), 0U) << help;
  for (const char* part : {"1 tripod", "2 ripple", "3 slow wave", "0/space stand", "a/<-", "d/->",
                           "f forward", "b backward", "q quit"}) {
    EXPECT_NE(help.find(part), std::string::npos) << "'" << part << "' missing: " << help;
  }
  // Every key of the table, and each key's bytes do what the help line says they do.
  for (const hl::DriveKey& k : hl::kDriveKeys) {
    EXPECT_NE(help.find(std::string(k.label) + " " + std::string(k.what)), std::string::npos)
        << k.label << ": " << help;
    for (const std::string_view bytes : k.bytes) {
      if (bytes.empty()) continue;
      int turn = 0;
      EXPECT_NE(hl::drive_request_of_key(bytes, turn), "") << k.label;
    }
  }
}
