// `hannibal drive --domain N [--send key=value ...]` (docs/contracts.md §2.9): drive commands
// to the body of the run on domain N, from the command line or from the keyboard.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hannibal::launcher {

// The keys of the interactive terminal: the one table the key handling and the help line
// are made from (README.md "Driving" documents them).
struct DriveKey {
  std::array<std::string_view, 2> bytes;  // what the terminal sends for it (one or two ways)
  std::string_view label;                 // how the help line names the key(s)
  std::string_view what;                  // what the help line says it does
  std::string_view request;               // the drive request it sends; empty: a turn step
  int turn_tenths = 0;                    // a turn step: tenths added to the turn (+ left)
};
inline constexpr std::string_view kArrowLeft = "\x1b[D";
inline constexpr std::string_view kArrowRight = "\x1b[C";
inline constexpr std::array<DriveKey, 8> kDriveKeys = {{
    {{"1", ""}, "1", "tripod", "gait=tripod", 0},
    {{"2", ""}, "2", "ripple", "gait=ripple", 0},
    {{"3", ""}, "3", "slow wave", "gait=slow_wave", 0},
    {{"0", " "}, "0/space", "stand", "gait=stand", 0},
    {{"a", kArrowLeft}, "a/<-", "turn +0.1 (left)", "", +1},
    {{"d", kArrowRight}, "d/->", "turn -0.1 (right)", "", -1},
    {{"f", ""}, "f", "forward", "direction=forward", 0},
    {{"b", ""}, "b", "backward", "direction=backward", 0},
}};
inline constexpr std::string_view kDriveQuitKey = "q";

// The request the key `bytes` (one key's bytes: a character, or an arrow's escape sequence)
// stands for, "" for none; `turn_tenths` is the turn the keys steer (kept in [-10, 10]).
std::string drive_request_of_key(std::string_view bytes, int& turn_tenths);
// "keys: 1 tripod  2 ripple ... q quit": every key of kDriveKeys, then the quit key.
std::string drive_help_line();

// With `sends` (key=value items, cluster::parse_drive_request): checks them, sends them as
// one command, waits for the body's acknowledgement and returns 0; 2 if they are bad
// (nothing sent), 1 if no run is on the domain within `wait` or the body does not
// acknowledge. Without: the interactive terminal (keys, a help line; stdin not a terminal:
// one request a line), until q, end of input or a signal.
int drive_command(std::uint32_t domain, const std::vector<std::string>& sends,
                  std::chrono::milliseconds wait);

}  // namespace hannibal::launcher
