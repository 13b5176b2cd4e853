#include "hannibal/transport/error.hpp"

#include <string>

namespace hannibal::transport {

std::string dds_error_text(dds_return_t code) {
  const char* name = dds_strretcode(code);
  return std::string(name != nullptr ? name : "unknown") + " (" + std::to_string(code) + ")";
}

DdsError::DdsError(std::string_view what, dds_return_t code)
    : std::runtime_error(std::string(what) + " failed: " + dds_error_text(code)), code_(code) {}

}  // namespace hannibal::transport
