#include "hannibal/transport/process.hpp"

#include <array>
#include <utility>
#include <vector>

namespace hannibal::transport {

namespace {

std::uint32_t status_of(const MatchTarget& target) noexcept {
  return target.side == MatchTarget::Side::writer ? DDS_PUBLICATION_MATCHED_STATUS
                                                  : DDS_SUBSCRIPTION_MATCHED_STATUS;
}

// Reads the target's current match count; reading resets the status' changed flag, so a
// match that comes after it triggers the waitset again.
std::uint32_t matched_count(const MatchTarget& target) {
  if (target.side == MatchTarget::Side::writer) {
    dds_publication_matched_status_t st{};
    check(dds_get_publication_matched_status(target.entity, &st), "publication_matched");
    return st.current_count;
  }
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(target.entity, &st), "subscription_matched");
  return st.current_count;
}

// Narrows an entity's status mask to its match status for the wait and restores it after.
class MatchStatusMask {
 public:
  explicit MatchStatusMask(const MatchTarget& target) : entity_(target.entity) {
    check(dds_get_status_mask(entity_, &previous_), "dds_get_status_mask");
    check(dds_set_status_mask(entity_, status_of(target)), "dds_set_status_mask");
  }
  MatchStatusMask(const MatchStatusMask&) = delete;
  MatchStatusMask& operator=(const MatchStatusMask&) = delete;
  MatchStatusMask(MatchStatusMask&& other) noexcept
      : entity_(std::exchange(other.entity_, 0)), previous_(other.previous_) {}
  MatchStatusMask& operator=(MatchStatusMask&&) = delete;
  ~MatchStatusMask() {
    if (entity_ > 0) dds_set_status_mask(entity_, previous_);  // best effort on the way out
  }

 private:
  dds_entity_t entity_;
  std::uint32_t previous_ = 0;
};

}  // namespace

MatchWait wait_for_matches(const Participant& participant, std::span<const MatchTarget> targets,
                           std::chrono::milliseconds timeout, dds_entity_t abort) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + timeout;
  std::vector<MatchStatusMask> masks;
  masks.reserve(targets.size());
  for (const MatchTarget& t : targets) masks.emplace_back(t);
  // Declared after the masks: the waitset (and its attachments) goes first.
  WaitSet waitset(participant);
  for (const MatchTarget& t : targets) waitset.attach(t.entity, 0);
  if (abort != 0) waitset.attach(abort, 1);
  for (;;) {
    bool all = true;
    for (const MatchTarget& t : targets) all = matched_count(t) >= t.count && all;
    if (all) return MatchWait::matched;
    if (abort != 0) {
      bool aborted = false;
      check(dds_read_guardcondition(abort, &aborted), "dds_read_guardcondition");
      if (aborted) return MatchWait::aborted;
    }
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - Clock::now());
    if (left.count() <= 0) return MatchWait::timed_out;
    std::array<dds_attach_t, 1> fired{};
    check(waitset.wait(fired, left.count()), "dds_waitset_wait (discovery)");
  }
}

}  // namespace hannibal::transport
