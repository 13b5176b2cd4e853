#include "hannibal/launcher/drive.hpp"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/drive.hpp"
#include "hannibal/launcher/cli.hpp"

namespace hannibal::launcher {

namespace {

volatile std::sig_atomic_t g_signal = 0;
termios g_saved{};
bool g_raw = false;

// The terminal goes back to how it was however the command ends: normally, or on a signal
// (tcsetattr is async-signal-safe), after which the signal is raised again.
void restore_terminal() noexcept {
  if (g_raw) tcsetattr(STDIN_FILENO, TCSANOW, &g_saved);
  g_raw = false;
}
extern "C" void on_signal(int sig) {
  g_signal = sig;
}

class RawTerminal {
 public:
  RawTerminal() {
    if (tcgetattr(STDIN_FILENO, &g_saved) != 0) return;
    termios raw = g_saved;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);  // keys one by one, not echoed
    raw.c_cc[VMIN] = 1;
    raw.c_cc[VTIME] = 0;
    g_raw = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~RawTerminal() { restore_terminal(); }
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;
};

// The next byte of stdin, nullopt at the end of input or a signal; waits in 100 ms slices.
std::optional<char> next_byte(int timeout_ms = -1) {
  for (int waited = 0; g_signal == 0;) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int n = poll(&p, 1, 100);
    if (n > 0) {
      char ch = 0;
      if (read(STDIN_FILENO, &ch, 1) != 1) return std::nullopt;
      return ch;
    }
    waited += 100;
    if (timeout_ms >= 0 && waited >= timeout_ms) return std::nullopt;
  }
  return std::nullopt;
}

// The bytes of the next key: one character, or a whole escape sequence (ESC [ ... up to its
// final byte, 0x40-0x7E: an arrow is ESC [ C/D, F9 is ESC [ 2 0 ~), so that no part of a
// sequence is read as a key of its own; nullopt at the end of input or a signal.
std::optional<std::string> next_key() {
  const std::optional<char> first = next_byte();
  if (!first) return std::nullopt;
  std::string key(1, *first);
  if (*first != 0x1b) return key;
  const std::optional<char> second = next_byte(50);
  if (!second) return key;
  key += *second;
  if (*second != '[' && *second != 'O') return key;
  constexpr std::size_t kLongestSequence = 16;
  while (key.size() < kLongestSequence) {
    const std::optional<char> more = next_byte(50);
    if (!more) break;
    key += *more;
    if (*more >= 0x40 && *more <= 0x7E) break;
  }
  return key;
}

int interactive(cluster::DrivePublisher& publisher) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT}) sigaction(sig, &sa, nullptr);
  const bool terminal = isatty(STDIN_FILENO) != 0;
  int rc = kExitOk;
  if (terminal) {
    RawTerminal raw;
    const std::string help = drive_help_line();
    std::cout << "[drive] domain " << publisher.domain() << ": " << help << std::endl;
    int turn_tenths = 0;
    while (const std::optional<std::string> key = next_key()) {
      if (*key == kDriveQuitKey || *key == "\x03" || *key == "\x04") break;  // q, Ctrl-C, Ctrl-D
      const std::string request = drive_request_of_key(*key, turn_tenths);
      if (request.empty()) {
        std::cout << "[drive] " << help << std::endl;
        continue;
      }
      const std::string error = cluster::drive_request(publisher, request);
      std::cout << "[drive] " << request << (error.empty() ? ": sent" : ": " + error) << std::endl;
    }
  } else {
    // stdin is a pipe or a file: one request a line
    std::string line;
    while (g_signal == 0 && std::getline(std::cin, line)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::string error = cluster::drive_request(publisher, line);
      std::cout << "[drive] " << line << (error.empty() ? ": sent" : ": " + error) << std::endl;
      if (!error.empty()) rc = kExitExpectationsFailed;
    }
  }
  restore_terminal();
  if (g_signal != 0) {
    signal(g_signal, SIG_DFL);
    raise(g_signal);
  }
  return rc;
}

}  // namespace

std::string drive_request_of_key(std::string_view bytes, int& turn_tenths) {
  for (const DriveKey& k : kDriveKeys) {
    if (bytes.empty() || (bytes != k.bytes[0] && bytes != k.bytes[1])) continue;
    if (!k.request.empty()) return std::string(k.request);
    turn_tenths = std::clamp(turn_tenths + k.turn_tenths, -10, 10);
    const int tenths = std::abs(turn_tenths);
    return std::string("turn=") + (turn_tenths < 0 ? "-" : "") + std::to_string(tenths / 10) + "." +
           std::to_string(tenths % 10);
  }
  return "";
}

std::string drive_help_line() {
  std::string line = "keys:";
  for (const DriveKey& k : kDriveKeys)
    line.append(" ").append(k.label).append(" ").append(k.what).append(" ");
  return line.append(" ").append(kDriveQuitKey).append(" quit");
}

int drive_command(std::uint32_t domain, const std::vector<std::string>& sends,
                  std::chrono::milliseconds wait) {
  std::optional<scenario::Command> change;
  if (!sends.empty()) {
    std::string request;
    for (const std::string& s : sends) request += s + "\n";
    try {
      change = cluster::parse_drive_request(request);
    } catch (const cluster::DriveRequestError& e) {
      std::cerr << "hannibal drive: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  cluster::DrivePublisher publisher(domain, "drive");
  if (!publisher.wait_for_body(wait)) {
    std::cerr << "hannibal drive: no run on DDS domain " << domain << " (no body process read "
              << "drive commands within " << std::chrono::duration<double>(wait).count()
              << " s; the domain is printed by hannibal launch)\n";
    return kExitExpectationsFailed;
  }
  if (!change) return interactive(publisher);
  const std::string error = publisher.send(*change);
  if (!error.empty()) {
    std::cerr << "hannibal drive: " << error << "\n";
    return kExitExpectationsFailed;
  }
  std::cout << "sent to the body on domain " << domain << "\n";
  return kExitOk;
}

}  // namespace hannibal::launcher
