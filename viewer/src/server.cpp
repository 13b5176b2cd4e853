#include "hannibal/viewer/server.hpp"

#include <httplib.h>
#include <pthread.h>
#include <signal.h>
#include <sys/random.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

#include "hannibal/viewer/run_data.hpp"

namespace hannibal::viewer {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxControlBody = 4096;
constexpr auto kStreamPoll = std::chrono::milliseconds(200);
constexpr int kStreamHeartbeatPolls = 10;  // a comment every 2 s: notices a gone client
constexpr std::size_t kStreamRowsPerEvent = 500;
constexpr std::string_view kTokenHeader = "X-Hannibal-Token";

void json_error(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(nlohmann::json{{"error", message}}.dump(), "application/json");
}

void json_ok(httplib::Response& res, const std::string& body) {
  res.status = 200;
  res.set_content(body, "application/json");
}

// Both strings are 32 hex digits; the comparison takes the same time wherever they differ.
bool same_token(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(static_cast<unsigned char>(a[i]) ^
                                       static_cast<unsigned char>(b[i]));
  return diff == 0;
}

std::size_t parse_count(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) throw RangeError(std::string("missing parameter '") + name + "'");
  const std::string v = req.get_param_value(name);
  if (v.empty() || v.size() > 12 || v.find_first_not_of("0123456789") != std::string::npos)
    throw RangeError(std::string("parameter '") + name + "': expected a tick number, got '" +
                     v.substr(0, 32) + "'");
  return static_cast<std::size_t>(std::stoull(v));
}

double parse_time(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) throw RangeError(std::string("missing parameter '") + name + "'");
  const std::string v = req.get_param_value(name);
  std::size_t used = 0;
  double t = 0;
  try {
    t = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(t))
    throw RangeError(std::string("parameter '") + name + "': expected a time in s, got '" +
                     v.substr(0, 32) + "'");
  return t;
}

std::string read_whole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One server-sent event.
std::string sse_event(std::string_view name, std::string_view data) {
  std::string e = "event: ";
  e.append(name).append("\ndata: ").append(data).append("\n\n");
  return e;
}

}  // namespace

std::string random_token() {
  std::array<unsigned char, 16> bytes{};
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = getrandom(bytes.data() + got, bytes.size() - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("getrandom failed: cannot make the viewer's token");
    }
    got += static_cast<std::size_t>(n);
  }
  static constexpr std::string_view kHex = "0123456789abcdef";
  std::string token;
  for (unsigned char b : bytes) {
    token += kHex[b >> 4U];
    token += kHex[b & 0xFU];
  }
  return token;
}

struct ViewServer::Impl {
  ViewServerOptions options;
  RunData data;
  httplib::Server http;
  std::thread thread;
  std::atomic<bool> stopping{false};
  int port = 0;

  explicit Impl(ViewServerOptions o) : options(std::move(o)), data(options.run_dir, options.live) {
    std::error_code ec;
    if (!fs::is_regular_file(options.web_root / "index.html", ec))
      throw std::runtime_error("the viewer's page is missing: no " +
                               (options.web_root / "index.html").string() + " (build the project)");
    if (options.token.empty()) options.token = random_token();
    routes();
    http.set_keep_alive_timeout(2);
    // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second
    // process could bind the same port and take the page's requests (and its token).
    http.set_socket_options([](socket_t sock) {
      const int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    });
    http.set_payload_max_length(kMaxControlBody);
    port = options.port == 0 ? http.bind_to_any_port(options.bind)
                             : (http.bind_to_port(options.bind, options.port) ? options.port : -1);
    if (port <= 0) {
      throw std::runtime_error("cannot listen on " + options.bind + ":" +
                               std::to_string(options.port) +
                               " (address in use, or not an address of this machine)");
    }
    thread = std::thread([this] {
      // Signals are the main thread's (the launcher's supervisor, `hannibal view`'s
      // sigwait); a client that goes away must not kill the process with SIGPIPE. The
      // thread pool's workers are started from here and inherit the mask.
      sigset_t set;
      sigemptyset(&set);
      sigaddset(&set, SIGINT);
      sigaddset(&set, SIGTERM);
      sigaddset(&set, SIGPIPE);
      pthread_sigmask(SIG_BLOCK, &set, nullptr);
      http.listen_after_bind();
    });
    // stop() must find the server running, or listen_after_bind would start after it.
    for (int i = 0; i < 500 && !http.is_running(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  // 0 when the request carries the token, else the HTTP status to answer.
  int check_token(const httplib::Request& req) const {
    std::string given;
    if (req.has_header(std::string(kTokenHeader))) {
      given = req.get_header_value(std::string(kTokenHeader));
    } else if (req.has_param("token")) {
      given = req.get_param_value("token");
    } else {
      return 401;
    }
    return same_token(given, options.token) ? 0 : 403;
  }

  // Wraps an /api/ handler: the token first, then range errors as 400.
  template <typename F>
  httplib::Server::Handler api(F&& f) {
    return [this, f = std::forward<F>(f)](const httplib::Request& req, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      if (const int status = check_token(req); status != 0) {
        json_error(
            res, status,
            status == 401 ? "missing token (X-Hannibal-Token header or ?token=)" : "wrong token");
        return;
      }
      try {
        if (options.live) data.refresh();
        f(req, res);
      } catch (const RangeError& e) {
        json_error(res, 400, e.what());
      }
    };
  }

  void serve_file(const fs::path& root, std::string_view relative, httplib::Response& res) {
    const std::optional<fs::path> file = resolve_static(root, relative);
    if (!file) {
      json_error(res, 404, "not found");
      return;
    }
    res.set_header("X-Content-Type-Options", "nosniff");
    // The page loads nothing from elsewhere (no CDN, no network): say so to the browser.
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'");
    res.set_content(read_whole(*file), std::string(content_type(*file)));
  }

  void routes() {
    http.Get("/api/meta", api([this](const httplib::Request&, httplib::Response& res) {
               nlohmann::json meta = nlohmann::json::parse(data.meta_json());
               meta["control"] = static_cast<bool>(options.control);
               json_ok(res, meta.dump());
             }));
    http.Get("/api/telemetry", api([this](const httplib::Request& req, httplib::Response& res) {
               json_ok(res, data.telemetry_json(parse_count(req, "from"), parse_count(req, "to")));
             }));
    http.Get("/api/bus", api([this](const httplib::Request& req, httplib::Response& res) {
               json_ok(res, data.bus_json(parse_time(req, "t0"), parse_time(req, "t1")));
             }));
    http.Get("/api/utilization", api([this](const httplib::Request&, httplib::Response& res) {
               json_ok(res, data.utilization_json());
             }));
    http.Get("/api/summary", api([this](const httplib::Request&, httplib::Response& res) {
               json_ok(res, data.summary_json());
             }));
    http.Get("/api/terrain", api([this](const httplib::Request&, httplib::Response& res) {
               json_ok(res, data.terrain_json());
             }));
    http.Get("/api/stream", api([this](const httplib::Request& req, httplib::Response& res) {
               stream(req, res);
             }));
    http.Post("/api/control", api([this](const httplib::Request& req, httplib::Response& res) {
                if (!options.control) {
                  json_error(res, 409,
                             options.live ? "this run takes no control requests"
                                          : "replay: no live run to drive");
                  return;
                }
                const std::string refused = options.control(req.body);
                if (!refused.empty()) {
                  json_error(res, 400, refused);
                  return;
                }
                json_ok(res, R"({"ok":true})");
              }));
    http.Get("/api/.*", api([](const httplib::Request& req, httplib::Response& res) {
               json_error(res, 404, "no endpoint " + req.path);
             }));
    http.Get("/three/(.*)", [this](const httplib::Request& req, httplib::Response& res) {
      serve_file(options.three_root, req.matches[1].str(), res);
    });
    http.Get("/(.*)", [this](const httplib::Request& req, httplib::Response& res) {
      serve_file(options.web_root, req.matches[1].str(), res);
    });
  }

  // Server-sent events: `rows` (telemetry rows from tick `tick`), `frames` (bus rows from
  // `frame`), `status` ({ticks, bus_frames, finished, complete}) on every change, `end`
  // once the run is over and everything was sent.
  void stream(const httplib::Request& req, httplib::Response& res) {
    std::size_t tick = req.has_param("tick") ? parse_count(req, "tick") : 0;
    std::size_t frame = req.has_param("frame") ? parse_count(req, "frame") : 0;
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, tick, frame, idle = 0](std::size_t, httplib::DataSink& sink) mutable {
          while (!stopping.load()) {
            data.refresh();
            const std::size_t ticks = data.ticks();
            const std::size_t frames = data.bus_frames();
            const bool finished = data.finished();
            std::string out;
            if (tick < ticks) {
              const std::size_t to = std::min(ticks, tick + kStreamRowsPerEvent);
              out += sse_event("rows", data.telemetry_json(tick, to));
              tick = to;
            }
            if (frame < frames) {
              const std::size_t to = std::min(frames, frame + kStreamRowsPerEvent);
              out += sse_event("frames", "{\"from\":" + std::to_string(frame) +
                                             ",\"frames\":" + data.bus_rows_json(frame, to) + "}");
              frame = to;
            }
            const bool caught_up = tick >= ticks && frame >= frames;
            if (!out.empty() || (finished && caught_up)) {
              out += sse_event("status", nlohmann::json{{"ticks", ticks},
                                                        {"bus_frames", frames},
                                                        {"finished", finished},
                                                        {"complete", data.complete()}}
                                             .dump());
            }
            if (finished && caught_up) {
              out += sse_event("end", "{}");
              sink.write(out.data(), out.size());
              sink.done();
              return true;
            }
            if (!out.empty()) {
              idle = 0;
              return sink.write(out.data(), out.size());
            }
            if (++idle >= kStreamHeartbeatPolls) {
              idle = 0;
              static constexpr std::string_view kBeat = ": keep-alive\n\n";
              return sink.write(kBeat.data(), kBeat.size());
            }
            std::this_thread::sleep_for(kStreamPoll);
          }
          return false;
        });
  }
};

ViewServer::ViewServer(ViewServerOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}

ViewServer::~ViewServer() {
  stop();
}

int ViewServer::port() const noexcept {
  return impl_->port;
}

const std::string& ViewServer::token() const noexcept {
  return impl_->options.token;
}

std::string ViewServer::url() const {
  std::string host = impl_->options.bind;
  if (host == "0.0.0.0" || host == "::" || host.empty()) host = "127.0.0.1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return "http://" + host + ":" + std::to_string(impl_->port) + "/?token=" + impl_->options.token;
}

void ViewServer::stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  impl_->http.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace hannibal::viewer
