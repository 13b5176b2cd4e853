#include <pthread.h>
#include <signal.h>

#include <iostream>

#include "hannibal/viewer/run_data.hpp"
#include "hannibal/viewer/server.hpp"

namespace hannibal::viewer {

bool run_view_command(const ViewCommand& command) {
  // SIGINT and SIGTERM are taken with sigwait below, so they are blocked before any
  // thread starts (the server's threads inherit the mask and never see them).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigset_t previous;
  pthread_sigmask(SIG_BLOCK, &stop_signals, &previous);
  bool served = true;
  try {
    ViewServer server(command.server);
    std::cout << "[hannibal] viewer of " << command.server.run_dir.string() << ": " << server.url()
              << "\n[hannibal] Ctrl-C stops it" << std::endl;
    if (command.on_listening) command.on_listening(server.url());
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    server.stop();
    std::cout << "[hannibal] viewer stopped (signal " << signal_number << ")" << std::endl;
  } catch (const RunDirError& e) {
    std::cerr << "hannibal view: " << e.what() << "\n";
    served = false;
  } catch (const std::runtime_error& e) {
    std::cerr << "hannibal view: " << e.what() << "\n";
    served = false;
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return served;
}

}  // namespace hannibal::viewer
