#include "hannibal/controller/wire_faults.hpp"

#include <algorithm>
#include <cmath>

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/scenario/validate.hpp"

namespace hannibal::controller {

namespace bl = hannibal::behavior;

static_assert(scenario::kMaxWireDelayTicks == bl::kMaxWireDelayTicks,
              "the scenario's delay range is the runtime's");

namespace {
constexpr double kTimeEps = 1e-9;  // fault times are compared at tick times

std::uint64_t fnv1a(std::string_view s) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}
}  // namespace

const std::vector<std::string>& wire_names() {
  static const std::vector<std::string> names = [] {
    const bl::Network net = build_centralised(ControllerParams{});
    std::vector<std::string> out;
    for (std::uint32_t w = 0; w < net.wire_count(); ++w) {
      const std::string& n = net.wire_name(bl::WireId{w});
      if (scenario::wire_name_problem(n).empty()) out.push_back(n);  // not sensors
    }
    std::sort(out.begin(), out.end());
    return out;
  }();
  return names;
}

bool has_wire(std::string_view name) {
  const auto& names = wire_names();
  return std::binary_search(names.begin(), names.end(), name);
}

bl::WireFault to_wire_fault(const scenario::Fault& f, std::uint64_t scenario_seed) noexcept {
  using K = scenario::WireFaultKind;
  const auto v = static_cast<std::int32_t>(std::lround(f.value));
  bl::WireFault w;
  switch (f.wire_kind) {
    case K::cut:
    case K::clear: w.kind = bl::WireFaultKind::cut; break;
    case K::stuck:
      w.kind = bl::WireFaultKind::stuck;
      w.value = static_cast<bl::Value>(std::clamp(v, -32768, 32767));
      break;
    case K::noise:
      w.kind = bl::WireFaultKind::noise;
      w.value = static_cast<bl::Value>(std::clamp(v, 1, 32767));
      break;
    case K::delay:
      w.kind = bl::WireFaultKind::delay;
      w.delay_ticks = static_cast<std::uint16_t>(std::clamp(v, 1, scenario::kMaxWireDelayTicks));
      break;
  }
  w.seed = scenario_seed * 0x9E3779B97F4A7C15ULL ^ fnv1a(f.target);
  return w;
}

std::string describe(const AppliedWireFault& a) {
  std::string out = "t=" + std::to_string(a.applied_t) + ": wire fault " +
                    std::string(scenario::to_string(a.fault.wire_kind)) + " on " + a.fault.target;
  if (scenario::wire_value_range(a.fault.wire_kind).takes_value)
    out += " (value " + std::to_string(std::lround(a.fault.value)) + ")";
  return out + " applied";
}

std::vector<AppliedWireFault> applied_wire_faults(const scenario::Scenario& s) {
  const double tick_s = s.controller.tick_ms / 1000.0;
  std::vector<AppliedWireFault> out;
  for (const scenario::Fault& f : s.faults) {
    if (f.action != scenario::FaultAction::wire) continue;
    const double k = std::ceil(f.t / tick_s - kTimeEps / tick_s);
    out.push_back({f, std::max(0.0, k) * tick_s});
  }
  return out;
}

std::optional<WireFaultSchedule::Entry> WireFaultSchedule::entry(const bl::Network& net,
                                                                 const scenario::Fault& f) const {
  if (f.action != scenario::FaultAction::wire) return std::nullopt;
  const auto w = net.find_wire(f.target);
  if (!w) return std::nullopt;
  if (!net.runs_source_of(*w)) return std::nullopt;  // another host's network applies it
  return Entry{f, *w, to_wire_fault(f, seed_)};
}

WireFaultSchedule::WireFaultSchedule(const bl::Network& net,
                                     const std::vector<scenario::Fault>& faults, std::uint64_t seed)
    : seed_(seed) {
  for (const scenario::Fault& f : faults) {
    if (auto e = entry(net, f)) entries_.push_back(std::move(*e));
  }
  std::stable_sort(entries_.begin(), entries_.end(),
                   [](const Entry& a, const Entry& b) { return a.fault.t < b.fault.t; });
  applied_.reserve(entries_.size());
}

bool WireFaultSchedule::add(const bl::Network& net, const scenario::Fault& fault) {
  auto e = entry(net, fault);
  if (!e) return false;
  e->at_run_time = true;
  // after those already applied: a fault whose time has passed applies at the next step
  const auto pos =
      std::upper_bound(entries_.begin() + static_cast<std::ptrdiff_t>(next_), entries_.end(),
                       e->fault.t, [](double t, const Entry& x) { return t < x.fault.t; });
  entries_.insert(pos, std::move(*e));
  applied_.reserve(entries_.size());
  return true;
}

std::size_t WireFaultSchedule::apply_due(const bl::Network& net, bl::Context& ctx,
                                         double sim_time) noexcept {
  std::size_t applied = 0;
  while (next_ < entries_.size() && entries_[next_].fault.t <= sim_time + kTimeEps) {
    const Entry& e = entries_[next_++];
    if (e.fault.wire_kind == scenario::WireFaultKind::clear) {
      net.clear_wire_fault(ctx, e.wire);
    } else if (net.set_wire_fault(ctx, e.wire, e.runtime) !=
               bl::Network::WireFaultResult::applied) {
      ++refused_;
      continue;
    }
    ++applied;
    if (applied_.size() < applied_.capacity()) applied_.push_back({next_ - 1, sim_time});
  }
  return applied;
}

std::vector<AppliedWireFault> WireFaultSchedule::applied() const {
  std::vector<AppliedWireFault> out;
  out.reserve(applied_.size());
  for (const Applied& a : applied_) out.push_back({entries_[a.entry].fault, a.t});
  return out;
}

std::vector<scenario::RecordedFault> WireFaultSchedule::injected(double tick_s) const {
  std::vector<scenario::RecordedFault> out;
  for (const Applied& a : applied_) {
    if (!entries_[a.entry].at_run_time) continue;
    scenario::Fault f = entries_[a.entry].fault;
    f.t = a.t;  // when it took effect, as physics and the bus record theirs
    out.push_back({std::move(f), static_cast<std::uint32_t>(std::llround(a.t / tick_s))});
  }
  return out;
}

void WireFaultSchedule::rewind() noexcept {
  next_ = 0;
  applied_.clear();
  refused_ = 0;
}

}  // namespace hannibal::controller
