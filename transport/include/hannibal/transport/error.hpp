// Every dds_* return code goes through check(): the one place where Cyclone's codes are
// turned into text.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include <dds/dds.h>

namespace hannibal::transport {

class DdsError : public std::runtime_error {
 public:
  DdsError(std::string_view what, dds_return_t code);
  dds_return_t code() const noexcept { return code_; }

 private:
  dds_return_t code_;
};

// Text for a Cyclone return code ("DDS_RETCODE_TIMEOUT (-10)").
std::string dds_error_text(dds_return_t code);

// Throws DdsError naming `what` when rc is negative; returns rc otherwise (entity
// handles and counts are non-negative).
inline dds_return_t check(dds_return_t rc, std::string_view what) {
  if (rc < 0) throw DdsError(what, rc);
  return rc;
}

}  // namespace hannibal::transport
