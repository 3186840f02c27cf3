// libFuzzer target for the PXI protocol decoders. Invariants checked on every
// input, besides "no crash, no sanitizer report":
//  - decode_pxi_frame never claims more bytes than it was given, and a decoded frame re-encodes
//    to a frame that decodes again to the same bytes (encode/decode idempotence);
//  - the streaming decoder, fed the input in chunks whose sizes come from the input, always
//    makes progress, never buffers more than its capacity, and every frame it accepts
//    round-trips the same way.
// Build: -DPROXGUARD_BUILD_FUZZERS=ON with clang (tests/fuzz/CMakeLists.txt).
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>

#include "proxguard/protocol/pxi_protocol.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

void check_round_trip(const proxguard::PxiMessage& m) {
  std::array<std::uint8_t, proxguard::kPxiMaxFrameBytes> a{};
  std::array<std::uint8_t, proxguard::kPxiMaxFrameBytes> b{};
  const std::size_t na = proxguard::encode_pxi(m, a);
  check(na == proxguard::pxi_frame_bytes(m.header.type));
  proxguard::PxiMessage again;
  check(proxguard::decode_pxi_frame(std::span<const std::uint8_t>(a.data(), na), again) ==
        proxguard::PxiDecodeStatus::kOk);
  const std::size_t nb = proxguard::encode_pxi(again, b);
  check(nb == na && std::memcmp(a.data(), b.data(), na) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using proxguard::PxiDecodeStatus;
  const std::span<const std::uint8_t> input(data, size);

  proxguard::PxiMessage m;
  std::size_t used = 0;
  const PxiDecodeStatus s = proxguard::decode_pxi_frame(input, m, &used);
  check(used <= size);
  if (s == PxiDecodeStatus::kOk) check_round_trip(m);

  proxguard::PxiStreamDecoder decoder;
  std::size_t pos = 0;
  std::size_t chunk_seed = size > 0 ? data[0] : 1;
  std::size_t guard = 0;
  while (pos < size) {
    const std::size_t chunk = std::min<std::size_t>(1 + chunk_seed % 97, size - pos);
    chunk_seed = chunk_seed * 31 + 7;
    std::span<const std::uint8_t> rest = input.subspan(pos, chunk);
    pos += chunk;
    while (!rest.empty()) {
      const std::size_t taken = decoder.feed(rest);
      rest = rest.subspan(taken);
      PxiDecodeStatus st;
      while ((st = decoder.poll(m)) != PxiDecodeStatus::kNeedMore) {
        check(++guard <= 4 * size + 16);  // every non-NeedMore result consumes at least one byte
        if (st == PxiDecodeStatus::kOk) check_round_trip(m);
      }
      check(decoder.buffered() <= 2 * proxguard::kPxiMaxFrameBytes);
      check(taken > 0 || rest.empty());  // after polling to NeedMore there is room again
    }
  }
  return 0;
}
