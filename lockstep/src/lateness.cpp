#include "hannibal/lockstep/lateness.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdio>

namespace hannibal::lockstep {

namespace {
constexpr int kExactBits = std::countr_zero(LatenessStats::kExactUs);      // 11
constexpr int kOctaveBits = std::countr_zero(LatenessStats::kOctaveBins);  // 10
}  // namespace

std::size_t LatenessStats::bin_of(std::uint64_t us) noexcept {
  if (us < kExactUs) return us;
  // The octave [2^msb, 2^(msb+1)) split into kOctaveBins bins of 2^(msb - 10) µs.
  const int msb = static_cast<int>(std::bit_width(us)) - 1;
  const int shift = msb - kOctaveBits;
  return kExactUs + static_cast<std::size_t>(msb - kExactBits) * kOctaveBins +
         static_cast<std::size_t>((us >> shift) - kOctaveBins);
}

std::uint64_t LatenessStats::lower_edge(std::size_t bin) noexcept {
  if (bin < kExactUs) return bin;
  const std::size_t octave = (bin - kExactUs) / kOctaveBins;
  const std::uint64_t within = (bin - kExactUs) % kOctaveBins;
  const int shift = static_cast<int>(octave) + kExactBits - kOctaveBits;
  return (kOctaveBins + within) << shift;
}

void LatenessStats::record(std::chrono::nanoseconds lateness) noexcept {
  const auto us = std::min<std::uint64_t>(
      kMaxUs, static_cast<std::uint64_t>(std::max<std::int64_t>(
                  0, std::chrono::duration_cast<std::chrono::microseconds>(lateness).count())));
  ++bins_[bin_of(us)];
  ++ticks_;
  max_us_ = std::max(max_us_, us);
}

LatenessSummary LatenessStats::summary() const noexcept {
  LatenessSummary s{.ticks = ticks_, .max_us = max_us_};
  if (ticks_ == 0) return s;
  // Nearest rank: the smallest value with at least ceil(p * n) samples at or below it.
  const auto rank = [&](std::uint64_t percent) { return (percent * ticks_ + 99) / 100; };
  const std::uint64_t want50 = rank(50);
  const std::uint64_t want99 = rank(99);
  std::uint64_t seen = 0;
  bool have50 = false;
  for (std::size_t bin = 0; bin < kBins; ++bin) {
    seen += bins_[bin];
    if (!have50 && seen >= want50) {
      s.p50_us = lower_edge(bin);
      have50 = true;
    }
    if (seen >= want99) {
      s.p99_us = lower_edge(bin);
      break;
    }
  }
  return s;
}

std::optional<double> host_steal_seconds() noexcept {
  std::FILE* f = std::fopen("/proc/stat", "re");
  if (f == nullptr) return std::nullopt;
  // The first line sums every CPU: user nice system idle iowait irq softirq steal ..., in
  // clock ticks.
  unsigned long long v[8] = {};
  const int got = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2],
                              &v[3], &v[4], &v[5], &v[6], &v[7]);
  std::fclose(f);
  const long hz = sysconf(_SC_CLK_TCK);
  if (got < 8 || hz <= 0) return std::nullopt;
  return static_cast<double>(v[7]) / static_cast<double>(hz);
}

std::uint64_t thread_involuntary_switches() noexcept {
  rusage u{};
  if (getrusage(RUSAGE_THREAD, &u) != 0) return 0;
  return static_cast<std::uint64_t>(u.ru_nivcsw);
}

}  // namespace hannibal::lockstep
