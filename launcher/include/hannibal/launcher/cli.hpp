// The `hannibal` command: parses the command line and dispatches to its subcommands.
#pragma once

namespace hannibal::launcher {

// Exit codes of the contract (docs/contracts.md §3).
inline constexpr int kExitOk = 0;
inline constexpr int kExitExpectationsFailed = 1;
inline constexpr int kExitBadInput = 2;

int run_cli(int argc, char** argv);

}  // namespace hannibal::launcher
