#include "hannibal/bus_emulator/trace_csv.hpp"

#include <charconv>
#include <fstream>
#include <ostream>

namespace hannibal::bus {

namespace {

void append_uint(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_time(std::string& out, Nanos t) {
  if (t == kNoTime) return;
  if (t < 0) {
    out.push_back('-');
    t = -t;
  }
  append_uint(out, static_cast<std::uint64_t>(t / kNanosPerSecond));
  out.push_back('.');
  char frac[9];
  auto f = static_cast<std::uint64_t>(t % kNanosPerSecond);
  for (int i = 8; i >= 0; --i) {
    frac[i] = static_cast<char>('0' + f % 10);
    f /= 10;
  }
  out.append(frac, sizeof frac);
}

void append_node(std::string& out, NodeId n) {
  const auto name = node_name(n);
  if (name.empty())
    append_uint(out, n);
  else
    out.append(name);
}

}  // namespace

std::string format_time(Nanos t) {
  std::string s;
  append_time(s, t);
  return s;
}

void append_csv_row(std::string& out, const FrameRecord& r) {
  append_time(out, r.t_queued);
  out.push_back(',');
  append_time(out, r.t_start);
  out.push_back(',');
  append_time(out, r.t_end);
  out.push_back(',');
  append_node(out, r.src);
  out.push_back(',');
  append_node(out, r.dst);
  out.push_back(',');
  append_uint(out, r.wire);
  out.push_back(',');
  append_uint(out, r.value);
  out.push_back(',');
  out.append(to_string(r.status));
}

void write_trace_csv(std::ostream& os, std::span<const FrameRecord> rows, bool header) {
  std::string buf;
  buf.reserve(1 << 16);
  if (header) {
    buf.append(kTraceCsvHeader);
    buf.push_back('\n');
  }
  for (const auto& r : rows) {
    append_csv_row(buf, r);
    buf.push_back('\n');
    if (buf.size() > (1 << 16) - 128) {
      os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
      buf.clear();
    }
  }
  os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
}

bool write_trace_csv_file(const std::string& path, std::span<const FrameRecord> rows, bool append) {
  std::ofstream f(path, append ? std::ios::app : std::ios::trunc);
  if (!f) return false;
  write_trace_csv(f, rows, !append);
  f.flush();
  return static_cast<bool>(f);
}

}  // namespace hannibal::bus
