#include "hannibal/launcher/cli.hpp"

int main(int argc, char** argv) {
  return hannibal::launcher::run_cli(argc, argv);
}
