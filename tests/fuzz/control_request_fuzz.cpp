// libFuzzer: parse_request never throws or crashes, and its result is consistent.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "proxguard/protocol/control_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const auto r = proxguard::ctl::parse_request(line, 512);  // noexcept: a throw would abort
  if (r.ok() == !r.error.empty()) std::abort();
  if (r.ok() && line.size() > 514) std::abort();  // over the limit (+"\r\n") must be rejected
  if (r.ok()) (void)proxguard::ctl::is_changing(r.request->cmd);
  return 0;
}
