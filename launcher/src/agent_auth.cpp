#include "hannibal/launcher/agent_auth.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

namespace hannibal::launcher {

namespace {

using Mac = std::array<std::uint8_t, 32>;

// The fields of a sample in one unambiguous byte string: a tag per type, integers as 8
// little-endian bytes, text and data with their length first.
class Message {
 public:
  explicit Message(std::string_view tag) { text(tag); }
  Message& number(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) bytes_.push_back(static_cast<char>((v >> (8 * i)) & 0xffU));
    return *this;
  }
  Message& signed_number(std::int64_t v) { return number(static_cast<std::uint64_t>(v)); }
  Message& text(std::string_view s) {
    number(s.size());
    bytes_.append(s);
    return *this;
  }
  Message& text(const char* s) { return text(std::string_view(s != nullptr ? s : "")); }
  Message& data(const std::uint8_t* p, std::size_t n) {
    number(n);
    if (n > 0) bytes_.append(reinterpret_cast<const char*>(p), n);
    return *this;
  }
  Mac mac(std::string_view token) const {
    Mac out{};
    unsigned int length = 0;
    if (HMAC(EVP_sha256(), token.data(), static_cast<int>(token.size()),
             reinterpret_cast<const unsigned char*>(bytes_.data()), bytes_.size(), out.data(),
             &length) == nullptr ||
        length != out.size())
      throw std::runtime_error("HMAC-SHA256 failed");
    return out;
  }

 private:
  std::string bytes_;
};

Message fields(const hannibal_agent_Heartbeat& h) {
  Message m("hannibal.agent.Heartbeat/1");
  m.text(h.name).number(h.role).number(h.session).text(h.address).number(h.count).number(
      h.incarnation);
  return m;
}

Message fields(const hannibal_agent_Request& r) {
  Message m("hannibal.agent.Request/1");
  m.number(r.session)
      .number(r.request_id)
      .text(r.agent)
      .number(r.incarnation)
      .number(r.kind)
      .text(r.process)
      .number(r.domain)
      .number(r.start_tick)
      .signed_number(r.signal_number)
      .number(r.grace_ms)
      .text(r.peers)
      .text(r.scenario);
  return m;
}

Message fields(const hannibal_agent_Event& e) {
  Message m("hannibal.agent.Event/1");
  m.number(e.session)
      .number(e.request_id)
      .text(e.agent)
      .number(e.kind)
      .text(e.process)
      .signed_number(e.pid)
      .signed_number(e.exit_code)
      .signed_number(e.term_signal)
      .signed_number(e.peak_rss_kb)
      .text(e.text);
  return m;
}

Message fields(const hannibal_agent_FileChunk& c) {
  Message m("hannibal.agent.FileChunk/1");
  m.number(c.session)
      .text(c.agent)
      .text(c.path)
      .number(c.offset)
      .number(c.last ? 1 : 0)
      .data(c.data._buffer, c.data._length);
  return m;
}

template <typename Sample>
void sign_sample(Sample& s, std::string_view token) {
  const Mac mac = fields(s).mac(token);
  std::memcpy(s.mac, mac.data(), mac.size());
}

template <typename Sample>
bool verify_sample(const Sample& s, std::string_view token) {
  const Mac mac = fields(s).mac(token);
  return CRYPTO_memcmp(s.mac, mac.data(), mac.size()) == 0;
}

}  // namespace

void sign(hannibal_agent_Heartbeat& h, std::string_view token) {
  sign_sample(h, token);
}
void sign(hannibal_agent_Request& r, std::string_view token) {
  sign_sample(r, token);
}
void sign(hannibal_agent_Event& e, std::string_view token) {
  sign_sample(e, token);
}
void sign(hannibal_agent_FileChunk& c, std::string_view token) {
  sign_sample(c, token);
}

bool verify(const hannibal_agent_Heartbeat& h, std::string_view token) {
  return verify_sample(h, token);
}
bool verify(const hannibal_agent_Request& r, std::string_view token) {
  return verify_sample(r, token);
}
bool verify(const hannibal_agent_Event& e, std::string_view token) {
  return verify_sample(e, token);
}
bool verify(const hannibal_agent_FileChunk& c, std::string_view token) {
  return verify_sample(c, token);
}

}  // namespace hannibal::launcher
