// bus.csv (docs/contracts.md §6.5): one row per frame, columns
//   t_queued,t_start,t_end,src,dst,wire,value,status
// times in seconds with 9 decimals (exact: the model keeps integer ns), empty when the
// message never reached the bus; src/dst as node names (body, L1..R3, all); status as
// to_string(FrameStatus).
#pragma once

#include <iosfwd>
#include <span>
#include <string>

#include "hannibal/bus_emulator/types.hpp"

namespace hannibal::bus {

inline constexpr std::string_view kTraceCsvHeader =
    "t_queued,t_start,t_end,src,dst,wire,value,status";

// "12.345678901"; "" for kNoTime.
std::string format_time(Nanos t);
// Appends one row (no newline) to `out`.
void append_csv_row(std::string& out, const FrameRecord& r);
// Writes the header (if asked) and the rows, one per line.
void write_trace_csv(std::ostream& os, std::span<const FrameRecord> rows, bool header = true);
// Same to a file (created or truncated, or appended without header). False on I/O error.
bool write_trace_csv_file(const std::string& path, std::span<const FrameRecord> rows,
                          bool append = false);

}  // namespace hannibal::bus
