// telemetry.csv (docs/contracts.md §6.4): one row per tick — t, body x y z roll pitch
// yaw, and per leg <leg>_phase (oscillator clock), <leg>_recovery (figure 10 waveform),
// <leg>_contact (foot on the ground, from physics); then M (stages per period in force)
// and present_mask (bit n set when controller node n answered this tick; 0 body, 1..6
// legs); then per leg <leg>_foot_x/_y/_z (foot sphere centre, world frame), per leg
// <leg>_lift/_swing/_ext (measured joint positions: rad, rad, m) and spine (rad); then per
// leg <leg>_behaviours and body_behaviours (the active behaviours, a bit mask).
#pragma once

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "hannibal/lockstep/server.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hannibal::physics {

struct ControllerState {
  std::array<int, model::kNumLegs> clock{};
  std::array<bool, model::kNumLegs> recovery{};
  int stages = 0;
  unsigned present_mask = 0;
  std::array<unsigned, model::kNumLegs> behaviours{};  // each leg's active behaviours (mask)
  unsigned body_behaviours = 0;
};

// Where finished telemetry rows go.
class RowSink {
 public:
  RowSink() = default;
  RowSink(const RowSink&) = delete;
  RowSink& operator=(const RowSink&) = delete;
  virtual ~RowSink() = default;
  virtual void write(double t, const Telemetry& tel, const ControllerState& c) noexcept = 0;
};

class TelemetryCsv final : public RowSink {
 public:
  // Creates (truncates) the file and writes the header; throws std::runtime_error.
  explicit TelemetryCsv(const std::filesystem::path& path);
  ~TelemetryCsv() override;
  // One row; flushed every 100 rows (a sim second) or once a quarter second of wall time has
  // passed since the last flush (lockstep::kRunFileFlushInterval), whichever comes first, so that a
  // crash loses little and a reader of the growing file (the live viewer) is at most that far
  // behind in realtime.
  void write(double t, const Telemetry& tel, const ControllerState& c) noexcept override;
  void flush() noexcept;

 private:
  std::unique_ptr<char[]> buffer_;  // stdio's, outlives file_ (closed in the destructor)
  std::FILE* file_ = nullptr;
  std::uint64_t rows_ = 0;
  std::chrono::steady_clock::time_point last_flush_ = std::chrono::steady_clock::now();
};

}  // namespace hannibal::physics
