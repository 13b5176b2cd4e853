// Discovery waits: blocking on a waitset until writers and readers have matched their peers
// (not on the tick path).
#pragma once

#include <chrono>
#include <cstdint>
#include <span>

#include <dds/dds.h>

#include "hannibal/transport/dds.hpp"

namespace hannibal::transport {

// A writer that needs `count` matched readers, or a reader that needs `count` matched writers.
struct MatchTarget {
  enum class Side { writer, reader };
  dds_entity_t entity = 0;
  Side side = Side::writer;
  std::uint32_t count = 1;
};

template <typename T>
MatchTarget match_target(const Writer<T>& writer, std::uint32_t readers = 1) noexcept {
  return {writer.handle(), MatchTarget::Side::writer, readers};
}
template <typename T>
MatchTarget match_target(const Reader<T>& reader, std::uint32_t writers = 1) noexcept {
  return {reader.handle(), MatchTarget::Side::reader, writers};
}

enum class MatchWait { matched, aborted, timed_out };

// Blocks on a waitset of `participant` (the targets' own) until every target has its count
// of matches, `abort` (a guard condition, e.g. the one the shutdown signal triggers; 0 for
// none) triggers, or `timeout` passes. Wakes on the targets' PUBLICATION_MATCHED /
// SUBSCRIPTION_MATCHED status conditions only: their other statuses and their read
// conditions are left as they were. Throws DdsError when a DDS call fails.
MatchWait wait_for_matches(const Participant& participant, std::span<const MatchTarget> targets,
                           std::chrono::milliseconds timeout, dds_entity_t abort = 0);

}  // namespace hannibal::transport
