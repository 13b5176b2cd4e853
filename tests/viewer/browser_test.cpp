// The page in a real browser: a short in-process run, `hannibal view` on a free port, and
// Debian's headless Chromium (SwiftShader's software WebGL) loading it. The page reports in
// its DOM how many ticks it loaded, its JavaScript errors and the variance of its 3D
// canvas; the screenshot is decoded here and its 3D region must not be blank either.
#include <signal.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/cluster/spawn.hpp"

namespace fs = std::filesystem;
using hannibal::cluster::spawn;
using hannibal::cluster::wait_exit_for;

namespace {

constexpr const char* kChromium = "/usr/bin/chromium";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<std::uint8_t> pixels;  // rows of width * channels bytes
};

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<std::uint8_t>(s[at])) << 24U) |
         (static_cast<std::uint32_t>(static_cast<std::uint8_t>(s[at + 1])) << 16U) |
         (static_cast<std::uint32_t>(static_cast<std::uint8_t>(s[at + 2])) << 8U) |
         static_cast<std::uint32_t>(static_cast<std::uint8_t>(s[at + 3]));
}

int paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// An 8-bit RGB or RGBA, non-interlaced PNG (what Chromium writes); nullopt otherwise.
std::optional<Image> decode_png(const std::string& file) {
  if (file.size() < 8 || file.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return std::nullopt;
  Image img;
  std::string idat;
  for (std::size_t at = 8; at + 8 <= file.size();) {
    const std::uint32_t len = be32(file, at);
    const std::string type = file.substr(at + 4, 4);
    if (at + 12 + len > file.size()) return std::nullopt;
    if (type == "IHDR") {
      img.width = static_cast<int>(be32(file, at + 8));
      img.height = static_cast<int>(be32(file, at + 12));
      const int depth = static_cast<std::uint8_t>(file[at + 16]);
      const int colour = static_cast<std::uint8_t>(file[at + 17]);
      const int interlace = static_cast<std::uint8_t>(file[at + 20]);
      if (depth != 8 || interlace != 0 || (colour != 2 && colour != 6)) return std::nullopt;
      img.channels = colour == 2 ? 3 : 4;
    } else if (type == "IDAT") {
      idat.append(file, at + 8, len);
    }
    at += 12 + len;
  }
  if (img.width <= 0 || img.height <= 0) return std::nullopt;
  const auto stride = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.channels);
  std::vector<std::uint8_t> raw((stride + 1) * static_cast<std::size_t>(img.height));
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) !=
          Z_OK ||
      raw_len != raw.size())
    return std::nullopt;
  img.pixels.assign(stride * static_cast<std::size_t>(img.height), 0);
  const auto bpp = static_cast<std::size_t>(img.channels);
  for (std::size_t y = 0; y < static_cast<std::size_t>(img.height); ++y) {
    const std::uint8_t filter = raw[y * (stride + 1)];
    const std::uint8_t* in = &raw[y * (stride + 1) + 1];
    std::uint8_t* out = &img.pixels[y * stride];
    const std::uint8_t* up = y > 0 ? &img.pixels[(y - 1) * stride] : nullptr;
    for (std::size_t x = 0; x < stride; ++x) {
      const int a = x >= bpp ? out[x - bpp] : 0;
      const int b = up ? up[x] : 0;
      const int c = (up && x >= bpp) ? up[x - bpp] : 0;
      int v = in[x];
      switch (filter) {
        case 0: break;
        case 1: v += a; break;
        case 2: v += b; break;
        case 3: v += (a + b) / 2; break;
        case 4: v += paeth(a, b, c); break;
        default: return std::nullopt;
      }
      out[x] = static_cast<std::uint8_t>(v & 0xFF);
    }
  }
  return img;
}

double luminance_variance(const Image& img, int x0, int y0, int x1, int y1) {
  double sum = 0, sum2 = 0;
  long n = 0;
  for (int y = y0; y < y1 && y < img.height; ++y) {
    for (int x = x0; x < x1 && x < img.width; ++x) {
      const std::uint8_t* p =
          &img.pixels[(static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) +
                       static_cast<std::size_t>(x)) *
                      static_cast<std::size_t>(img.channels)];
      const double l = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
      sum += l;
      sum2 += l * l;
      ++n;
    }
  }
  if (n == 0) return 0;
  const double mean = sum / static_cast<double>(n);
  return sum2 / static_cast<double>(n) - mean * mean;
}

hannibal::cluster::SpawnOptions to_log(const fs::path& out, const fs::path& err) {
  hannibal::cluster::SpawnOptions o;
  o.stdout_file = out;
  o.stderr_file = err;
  return o;
}

// The behaviour events the page should find: rising edges of the bits of every
// `*_behaviours` column of telemetry.csv, from the second row on.
int behaviour_events(const std::string& telemetry) {
  std::istringstream in(telemetry);
  std::string line;
  std::getline(in, line);
  std::vector<std::size_t> cols;
  std::size_t i = 0;
  for (std::istringstream h(line); std::getline(h, line, ','); ++i) {
    if (line.size() > 11 && line.compare(line.size() - 11, 11, "_behaviours") == 0)
      cols.push_back(i);
  }
  int events = 0;
  std::vector<long> prev;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::istringstream r(line); std::getline(r, line, ',');) cells.push_back(line);
    std::vector<long> cur;
    cur.reserve(cols.size());
    for (std::size_t c : cols) cur.push_back(std::stol(cells.at(c)));
    for (std::size_t c = 0; c < cur.size() && !prev.empty(); ++c)
      events += __builtin_popcountl(static_cast<unsigned long>(cur[c] & ~prev[c]));
    prev = cur;
  }
  return events;
}

// How many duty windows of `window_s` from t = 0 reach the last bus time of bus.csv.
std::size_t windows_with_bus_time(const std::string& bus, double window_s) {
  std::istringstream in(bus);
  std::string line;
  std::getline(in, line);
  double last = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::istringstream r(line); std::getline(r, line, ',');) cells.push_back(line);
    if (cells.size() > 2 && !cells[1].empty()) last = std::max(last, std::stod(cells[2]));
  }
  return last < 0 ? 0 : static_cast<std::size_t>(std::ceil(last / window_s - 1e-9));
}

std::string attribute(const std::string& body_tag, const std::string& name) {
  const std::regex re(name + "=\"([^\"]*)\"");
  std::smatch m;
  return std::regex_search(body_tag, m, re) ? m[1].str() : std::string();
}

}  // namespace

TEST(Browser, ReplayPageLoadsEveryTickAndDrawsTheRobot) {
  if (access(kChromium, X_OK) != 0)
    GTEST_SKIP() << "chromium is not installed (" << kChromium << ")";
  const fs::path work = fs::path(HANNIBAL_TEST_OUT) / ("browser_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path run = work / "run";

  // A 2 s walk: 201 ticks, a turn command at 1 s and a sensor fault at 1.5 s.
  const std::string scenario = std::string(HANNIBAL_VIEWER_TESTS) + "/short_walk.yaml";
  const pid_t launch = spawn(
      HANNIBAL_BIN,
      {"launch", scenario, "--in-process", "--out", run.string(), "--no-plots", "--no-progress"},
      to_log(work / "launch.log", work / "launch.log"));
  const auto launched = wait_exit_for(launch, std::chrono::seconds(60));
  ASSERT_TRUE(launched) << "hannibal launch did not end";
  ASSERT_EQ(launched->exit_code, 0) << slurp(work / "launch.log");

  const pid_t view = spawn(HANNIBAL_BIN, {"view", run.string(), "--port", "0"},
                           to_log(work / "view.log", work / "view.log"));
  std::string url;
  const std::regex url_re(R"(http://127\.0\.0\.1:[0-9]+/\?token=[0-9a-f]{32})");
  for (int i = 0; i < 100 && url.empty(); ++i) {
    std::smatch m;
    const std::string log = slurp(work / "view.log");
    if (std::regex_search(log, m, url_re)) url = m[0].str();
    if (url.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_FALSE(url.empty()) << "no URL from hannibal view: " << slurp(work / "view.log");

  const fs::path shot = work / "viewer.png";
  const pid_t browser =
      spawn(kChromium,
            {"--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
             "--enable-unsafe-swiftshader", "--no-first-run", "--disable-extensions",
             "--user-data-dir=" + (work / "chromium").string(), "--window-size=1280,800",
             "--virtual-time-budget=5000", "--screenshot=" + shot.string(), "--dump-dom", url},
            to_log(work / "dom.html", work / "chromium.log"));
  const auto browsed = wait_exit_for(browser, std::chrono::seconds(120));
  kill(view, SIGTERM);
  const auto viewed = wait_exit_for(view, std::chrono::seconds(10));
  ASSERT_TRUE(browsed) << "chromium did not end in 120 s";
  ASSERT_TRUE(viewed) << "hannibal view did not stop on SIGTERM";
  EXPECT_EQ(viewed->exit_code, 0) << slurp(work / "view.log");

  const std::string dom = slurp(work / "dom.html");
  std::smatch body;
  ASSERT_TRUE(std::regex_search(dom, body, std::regex("<body[^>]*>"))) << dom.substr(0, 2000);
  const std::string tag = body[0].str();
  EXPECT_EQ(attribute(tag, "data-loaded"), "1") << tag;
  EXPECT_EQ(attribute(tag, "data-ticks"), "201") << tag;
  EXPECT_EQ(attribute(tag, "data-errors"), "0") << tag << " " << attribute(tag, "data-last-error");
  // The timeline's markers, as the page drew them: the scenario's command and fault, and
  // every behaviour event of the telemetry (the page's count and the telemetry's agree).
  EXPECT_EQ(attribute(tag, "data-command-markers"), "1") << tag;
  EXPECT_EQ(attribute(tag, "data-fault-markers"), "1") << tag;
  const int events = behaviour_events(slurp(run / "telemetry.csv"));
  EXPECT_GT(events, 0) << "the run has no behaviour events to mark";
  EXPECT_EQ(attribute(tag, "data-behaviour-events"), std::to_string(events)) << tag;
  EXPECT_EQ(attribute(tag, "data-behaviour-markers"), std::to_string(events)) << tag;
  // The bus bar: one bar per 100 ms duty window, up to the last window with bus time.
  EXPECT_EQ(attribute(tag, "data-utilization-windows"),
            std::to_string(windows_with_bus_time(slurp(run / "bus.csv"), 0.1)))
      << tag;
  const std::string variance = attribute(tag, "data-canvas-variance");
  ASSERT_FALSE(variance.empty()) << tag;
  EXPECT_GT(std::stod(variance), 50.0) << "the 3D canvas looks blank: " << tag;

  const std::optional<Image> img = decode_png(slurp(shot));
  ASSERT_TRUE(img) << "no decodable screenshot at " << shot;
  EXPECT_EQ(img->width, 1280);
  EXPECT_EQ(img->height, 800);
  // The 3D view is the top left (below the header, left of the side panel).
  EXPECT_GT(luminance_variance(*img, 20, 60, 900, 400), 50.0)
      << "the 3D view of the screenshot is blank";
  if (!HasFailure()) fs::remove_all(work);  // kept for a look when something failed
}
