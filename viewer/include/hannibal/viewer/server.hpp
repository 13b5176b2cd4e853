// The viewer's HTTP server (cpp-httplib): the page, three.js and the JSON endpoints of a
// run directory (docs/contracts.md §9), for a finished run (replay) or one that is going on
// (live: the files are re-read as they grow and /api/stream pushes new rows).
//
// Security (§9.3): it binds 127.0.0.1 unless told otherwise; every /api/ request needs the
// server's token (128 random bits, in the URL it prints), given as the X-Hannibal-Token
// header or the `token` query parameter: none is 401, a wrong one 403; static files come
// from two fixed roots only (static_files.hpp).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "hannibal/viewer/static_files.hpp"

namespace hannibal::viewer {

// Where a live run's control requests go (the launcher wires it to the control topic). The
// request is the POST body: one or more `key=value` lines in the syntax of
// `hannibal drive --send` (gait=tripod|ripple|slow_wave|stand, turn=<-1..1>,
// direction=forward|backward). Returns "" when accepted, otherwise why it was refused.
using ControlSink = std::function<std::string(std::string_view request)>;

struct ViewServerOptions {
  std::filesystem::path run_dir;
  std::string bind = "127.0.0.1";
  int port = 0;                    // 0: a free one
  std::filesystem::path web_root;  // the page (default_web_root); required
  std::filesystem::path three_root = kThreeJsRoot;
  bool live = false;    // the run is going on: re-read the files, stream new rows
  ControlSink control;  // none: control requests get 409 (a replay has nothing to drive)
  std::string token;    // "" = 128 random bits
};

class ViewServer {
 public:
  // Opens the run directory (RunDirError when it cannot be shown) and binds the port
  // (std::runtime_error naming the address when it cannot). Serving starts at once, on
  // threads of its own that block SIGINT, SIGTERM and SIGPIPE.
  explicit ViewServer(ViewServerOptions options);
  ~ViewServer();  // stops
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  int port() const noexcept;
  const std::string& token() const noexcept;
  // http://<address>:<port>/?token=<token> (127.0.0.1 for a wildcard bind).
  std::string url() const;
  // Stops listening, ends the streams, joins the threads. Idempotent.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A fresh token: 128 bits from getrandom(2), as 32 hex digits.
std::string random_token();

// `hannibal view RUN_DIR`: serve until SIGINT or SIGTERM. Prints the URL, then calls
// `on_listening` with it (the command line opens a browser there with --open). Returns the
// exit code of the contract (0, or 2 for a bad run directory or an address that cannot be
// bound, with a message on stderr).
struct ViewCommand {
  ViewServerOptions server;
  std::function<void(const std::string& url)> on_listening;
};
// Serves until SIGINT/SIGTERM: true. False when the run directory or the address is bad
// input (the message printed); the launcher maps both to its exit codes.
bool run_view_command(const ViewCommand& command);

}  // namespace hannibal::viewer
