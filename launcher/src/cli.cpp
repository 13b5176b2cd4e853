#include "hannibal/launcher/cli.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {

namespace {
int check_command(const std::string& file) {
  try {
    const scenario::Scenario s = scenario::load_scenario(file);
    std::cout << scenario::to_yaml(s);
    return kExitOk;
  } catch (const scenario::ScenarioError& e) {
    std::cerr << "hannibal check: " << e.what() << "\n";
    return kExitBadInput;
  }
}
}  // namespace

int run_cli(int argc, char** argv) {
  CLI::App app{"hannibal: a distributed simulation of MIT's hexapod Hannibal"};
  app.require_subcommand(1);

  std::string check_file;
  CLI::App* check = app.add_subcommand("check", "Validate a scenario file and print it resolved (exit 2 if bad)");
  check->add_option("SCENARIO", check_file, "scenario YAML file")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitBadInput;
  }
  if (check->parsed()) return check_command(check_file);
  return kExitBadInput;
}

}  // namespace hannibal::launcher
