// `hannibal drive --domain N [--send key=value ...]` (docs/contracts.md §2.9): drive commands
// to the body of the run on domain N, from the command line or from the keyboard.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace hannibal::launcher {

// With `sends` (key=value items, cluster::parse_drive_request): checks them, sends them as
// one command, waits for the body's acknowledgement and returns 0; 2 if they are bad
// (nothing sent), 1 if no run is on the domain within `wait` or the body does not
// acknowledge. Without: the interactive terminal (keys, a help line; stdin not a terminal:
// one request a line), until q, end of input or a signal.
int drive_command(std::uint32_t domain, const std::vector<std::string>& sends,
                  std::chrono::milliseconds wait);

}  // namespace hannibal::launcher
