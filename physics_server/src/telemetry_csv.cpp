#include "hannibal/physics_server/telemetry_csv.hpp"

#include <stdexcept>
#include <string>

namespace hannibal::physics {

namespace {
constexpr std::size_t kBufferBytes = std::size_t{1} << 20;  // 100 rows are about 130 KiB
}  // namespace

TelemetryCsv::TelemetryCsv(const std::filesystem::path& path)
    : buffer_(std::make_unique<char[]>(kBufferBytes)), file_(std::fopen(path.c_str(), "w")) {
  if (file_ == nullptr) throw std::runtime_error("cannot write " + path.string());
  // Larger than the 100 rows between flushes, so that stdio never writes part of a row:
  // a process killed at any moment leaves whole rows only. (glibc ignores the size unless
  // it is given the buffer.)
  if (std::setvbuf(file_, buffer_.get(), _IOFBF, kBufferBytes) != 0)
    throw std::runtime_error("cannot buffer " + path.string());
  std::string header = "t,x,y,z,roll,pitch,yaw";
  for (std::string_view leg : model::kLegNames) {
    const std::string l(leg);
    header.append(",")
        .append(l)
        .append("_phase,")
        .append(l)
        .append("_recovery,")
        .append(l)
        .append("_contact");
  }
  header += ",M,present_mask";
  // Appended after the original columns, so readers by position keep working.
  for (std::string_view leg : model::kLegNames) {
    for (const char* axis : {"_foot_x", "_foot_y", "_foot_z"})
      header.append(",").append(leg).append(axis);
  }
  for (std::string_view leg : model::kLegNames) {
    for (const char* joint : {"_lift", "_swing", "_ext"})
      header.append(",").append(leg).append(joint);
  }
  header += ",spine";
  for (std::string_view leg : model::kLegNames)
    header.append(",").append(leg).append("_behaviours");
  header += ",body_behaviours\n";
  std::fputs(header.c_str(), file_);
}

TelemetryCsv::~TelemetryCsv() {
  if (file_ != nullptr) std::fclose(file_);
}

void TelemetryCsv::write(double t, const Telemetry& tel, const ControllerState& c) noexcept {
  std::fprintf(file_, "%.3f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", t, tel.x, tel.y, tel.z, tel.roll,
               tel.pitch, tel.yaw);
  for (std::size_t leg = 0; leg < model::kNumLegs; ++leg) {
    std::fprintf(file_, ",%d,%d,%d", c.clock[leg], c.recovery[leg] ? 1 : 0,
                 tel.contact[leg] ? 1 : 0);
  }
  std::fprintf(file_, ",%d,%u", c.stages, c.present_mask);
  for (const model::Vec3& p : tel.foot) std::fprintf(file_, ",%.9g,%.9g,%.9g", p.x, p.y, p.z);
  for (const model::LegJoints& q : tel.joints) {
    std::fprintf(file_, ",%.9g,%.9g,%.9g", q[static_cast<std::size_t>(model::Joint::lift)],
                 q[static_cast<std::size_t>(model::Joint::swing)],
                 q[static_cast<std::size_t>(model::Joint::extension)]);
  }
  std::fprintf(file_, ",%.9g", tel.spine);
  for (unsigned b : c.behaviours) std::fprintf(file_, ",%u", b);
  std::fprintf(file_, ",%u\n", c.body_behaviours);
  const auto now = std::chrono::steady_clock::now();
  if (++rows_ % 100 == 0 || now - last_flush_ >= lockstep::kRunFileFlushInterval) {
    std::fflush(file_);
    last_flush_ = now;
  }
}

void TelemetryCsv::flush() noexcept {
  std::fflush(file_);
  last_flush_ = std::chrono::steady_clock::now();
}

}  // namespace hannibal::physics
