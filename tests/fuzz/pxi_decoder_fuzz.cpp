// libFuzzer target for the PXI protocol decoders (lib/src/protocol/pxi_protocol.cpp), checked
// against docs/pxi-protocol.md rather than against themselves.
//
// Input: one control byte, then the bytes on the wire. Control byte & 3:
//   0  the bytes as they are (CRC errors, garbage, truncation: the pre-CRC checks);
//   1  every frame found in the bytes (magic, length in [28, 188], fits) gets its CRC recomputed
//      over [0, length - 4) as the encoder does, so mutated fields reach the post-CRC checks;
//   2  as 1, and first the length field is set to the size of the frame's type when the type is
//      known (so the payload checks are reached without guessing the length);
//   3  as 1.
// Invariants, besides "no crash, no sanitizer report":
//  - decode_pxi_frame: the status is the one the document's rules give for the bytes (a
//    reference classifier written from the document, with its own bitwise CRC-32); the header
//    checks come in the document's order (version, type, length); a payload error is one of the
//    rules the frame breaks, and kOk only when it breaks none; the consumed byte count is 0 / 1 /
//    the frame length as documented;
//  - a decoded frame: every field equals the big-endian bytes at its documented offset, and
//    re-encoding it gives the input frame with its reserved bytes zeroed (the input frame itself
//    when those are zero, which they are on the wire);
//  - PxiStreamDecoder fed the bytes in chunks whose sizes come from the input gives the same
//    frames and errors, in the same order, and skips the same number of bytes as a one-shot
//    resynchronising scan of the whole buffer with decode_pxi_frame, never buffers more than
//    its capacity, and ends with the same bytes left over.
// Build: -DPROXGUARD_BUILD_FUZZERS=ON with clang (tests/fuzz/CMakeLists.txt).
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <vector>

#include "proxguard/protocol/pxi_protocol.hpp"

namespace {

using proxguard::PxiDecodeStatus;
using proxguard::PxiMessage;
using proxguard::PxiMessageType;

void check(bool ok) {
  if (!ok) std::abort();
}

std::uint16_t be16(const std::uint8_t* p) { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }
std::uint32_t be32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(be16(p)) << 16) | be16(p + 2);
}
std::uint64_t be64(const std::uint8_t* p) {
  return (static_cast<std::uint64_t>(be32(p)) << 32) | be32(p + 4);
}
double bef64(const std::uint8_t* p) { return std::bit_cast<double>(be64(p)); }
void put_be16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put_be32(std::uint8_t* p, std::uint32_t v) {
  put_be16(p, static_cast<std::uint16_t>(v >> 16));
  put_be16(p + 2, static_cast<std::uint16_t>(v));
}
bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// The document's CRC-32 recipe, bit by bit (no table), independent of crc32_ieee.
std::uint32_t reference_crc(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
  }
  return ~c;
}

constexpr std::size_t kMinFrame = proxguard::kPxiHeaderBytes + proxguard::kPxiCrcBytes;  // 28
constexpr std::size_t kMaxFrame = proxguard::kPxiMaxFrameBytes;                          // 188

// Documented frame size of a type code, 0 when unknown.
std::size_t documented_size(std::uint16_t type) {
  switch (type) {
    case 1:
      return 60;
    case 2:
      return 188;
    case 3:
      return 180;
    case 4:
      return 44;
    case 5:
      return 36;
    default:
      return 0;
  }
}

// Reserved byte ranges [from, to) of a frame of a known type (header: 10..12).
struct Range {
  std::size_t from, to;
};
std::vector<Range> reserved_ranges(std::uint16_t type) {
  std::vector<Range> r{{10, 12}};
  switch (type) {
    case 1:
      r.push_back({36, 40});
      break;
    case 2:
      r.push_back({26, 28});
      r.push_back({36, 40});
      break;
    case 3:
      r.push_back({25, 26});
      r.push_back({36, 40});
      break;
    case 4:
      r.push_back({28, 32});
      break;
    case 5:
      r.push_back({26, 28});
      break;
    default:
      break;
  }
  return r;
}

bool magic_at(const std::uint8_t* p, std::size_t avail) {
  return std::equal(p, p + std::min<std::size_t>(avail, 4), proxguard::kPxiMagic.begin());
}

// Control byte modes 1-3: recompute the CRC (and for mode 2 first the length) of every frame
// found by scanning the bytes as a receiver would.
void fix_up(std::vector<std::uint8_t>& b, unsigned mode) {
  std::size_t pos = 0;
  while (pos + 12 <= b.size()) {
    std::uint8_t* p = b.data() + pos;
    if (!magic_at(p, 4)) {
      ++pos;
      continue;
    }
    if (mode == 2) {
      if (const std::size_t want = documented_size(be16(p + 6)); want != 0)
        put_be16(p + 8, static_cast<std::uint16_t>(want));
    }
    const std::size_t len = be16(p + 8);
    if (len < kMinFrame || len > kMaxFrame || pos + len > b.size()) {
      ++pos;
      continue;
    }
    put_be32(p + len - 4, proxguard::crc32_ieee(std::span<const std::uint8_t>(p, len - 4)));
    pos += len;
  }
}

bool all_finite_at(const std::uint8_t* p, std::size_t offset, int count) {
  for (int i = 0; i < count; ++i) {
    if (!std::isfinite(bef64(p + offset + 8 * static_cast<std::size_t>(i)))) return false;
  }
  return true;
}

// The rules of docs/pxi-protocol.md ("Receiving: validation and resynchronisation") applied to
// bytes[0, n): the expected status (for the payload rules: the set of statuses the frame earns).
struct Expected {
  PxiDecodeStatus status = PxiDecodeStatus::kOk;  // a header-level or framing result, or kOk
  std::size_t consumed = 0;
  std::uint32_t payload_errors = 0;  // bit per PxiDecodeStatus, when status is kOk
};

std::uint32_t bit(PxiDecodeStatus s) { return 1U << static_cast<unsigned>(s); }

Expected classify(const std::uint8_t* p, std::size_t n) {
  auto done = [](PxiDecodeStatus status, std::size_t consumed) {
    Expected r;
    r.status = status;
    r.consumed = consumed;
    return r;
  };
  if (n < 4) return done(magic_at(p, n) ? PxiDecodeStatus::kNeedMore : PxiDecodeStatus::kGarbage, 0);
  if (!magic_at(p, 4)) return done(PxiDecodeStatus::kGarbage, 1);
  if (n < 12) return done(PxiDecodeStatus::kNeedMore, 0);
  const std::size_t len = be16(p + 8);
  if (len < kMinFrame || len > kMaxFrame) return done(PxiDecodeStatus::kBadLength, 1);
  if (n < len) return done(PxiDecodeStatus::kNeedMore, 0);
  if (be32(p + len - 4) != reference_crc(p, len - 4)) return done(PxiDecodeStatus::kBadCrc, 1);
  // Intact frame: every further error consumes it.
  const std::uint16_t type = be16(p + 6);
  if (be16(p + 4) != 1) return done(PxiDecodeStatus::kBadVersion, len);
  if (documented_size(type) == 0) return done(PxiDecodeStatus::kBadType, len);
  if (documented_size(type) != len) return done(PxiDecodeStatus::kBadLength, len);
  Expected e = done(PxiDecodeStatus::kOk, len);
  switch (type) {
    case 1: {
      const std::uint16_t role = be16(p + 24);
      if (role != 1 && role != 2) e.payload_errors |= bit(PxiDecodeStatus::kBadField);
      if (be16(p + 26) > 8) e.payload_errors |= bit(PxiDecodeStatus::kBadJointCount);
      break;
    }
    case 2: {
      const std::uint8_t mode = p[24];
      const double duration = bef64(p + 40);
      if (p[25] > 8) e.payload_errors |= bit(PxiDecodeStatus::kBadJointCount);
      if (!std::isfinite(duration) || !all_finite_at(p, 56, 16))
        e.payload_errors |= bit(PxiDecodeStatus::kNonFinite);
      if (mode != 1 && mode != 2) e.payload_errors |= bit(PxiDecodeStatus::kBadField);
      if (mode == 1 && !(duration > 0.0)) e.payload_errors |= bit(PxiDecodeStatus::kBadField);
      break;
    }
    case 3:
      if (p[24] > 8) e.payload_errors |= bit(PxiDecodeStatus::kBadJointCount);
      if (!all_finite_at(p, 48, 16)) e.payload_errors |= bit(PxiDecodeStatus::kNonFinite);
      break;
    default:
      break;
  }
  return e;
}

// A kOk decode of the frame at p: every field is the bytes at its offset, and re-encoding gives
// the frame with zeroed reserved bytes and a recomputed CRC.
void check_fields(const PxiMessage& m, const std::uint8_t* p) {
  const std::uint16_t type = be16(p + 6);
  check(m.header.version == be16(p + 4) && m.header.version == 1);
  check(static_cast<std::uint16_t>(m.header.type) == type);
  check(m.header.sequence == be32(p + 12));
  check(m.header.timestamp_ns == be64(p + 16));
  switch (m.header.type) {
    case PxiMessageType::kHello: {
      const auto& h = m.hello;
      check(static_cast<std::uint16_t>(h.role) == be16(p + 24));
      check(h.joint_count == be16(p + 26) && h.joint_count <= 8);
      check(h.software_version == be32(p + 28));
      check(h.session_id == be32(p + 32));
      check(std::memcmp(h.name.data(), p + 40, 16) == 0);
      break;
    }
    case PxiMessageType::kCommand: {
      const auto& c = m.command;
      check(static_cast<std::uint8_t>(c.mode) == p[24]);
      check(c.joint_count == p[25] && c.joint_count <= 8);
      check(c.session_id == be32(p + 28));
      check(c.state_sequence == be32(p + 32));
      check(same_bits(c.segment_duration_s, bef64(p + 40)) && std::isfinite(c.segment_duration_s));
      check(c.mode != proxguard::PxiMode::kTrack || c.segment_duration_s > 0.0);
      check(c.source_timestamp_ns == be64(p + 48));
      for (std::size_t i = 0; i < 8; ++i) {
        check(same_bits(c.position_rad[i], bef64(p + 56 + 8 * i)) && std::isfinite(c.position_rad[i]));
        check(same_bits(c.velocity_rad_s[i], bef64(p + 120 + 8 * i)) && std::isfinite(c.velocity_rad_s[i]));
      }
      break;
    }
    case PxiMessageType::kJointState: {
      const auto& s = m.joint_state;
      check(s.joint_count == p[24] && s.joint_count <= 8);
      check(s.status == be16(p + 26));
      check(s.session_id == be32(p + 28));
      check(s.last_command_sequence == be32(p + 32));
      check(s.measured_timestamp_ns == be64(p + 40));
      for (std::size_t i = 0; i < 8; ++i) {
        check(same_bits(s.position_rad[i], bef64(p + 48 + 8 * i)) && std::isfinite(s.position_rad[i]));
        check(same_bits(s.velocity_rad_s[i], bef64(p + 112 + 8 * i)) && std::isfinite(s.velocity_rad_s[i]));
      }
      break;
    }
    case PxiMessageType::kHeartbeat:
      check(m.heartbeat.session_id == be32(p + 24));
      check(m.heartbeat.echo_timestamp_ns == be64(p + 32));
      break;
    case PxiMessageType::kHold:
      check(m.hold.reason == be16(p + 24));
      check(m.hold.session_id == be32(p + 28));
      break;
    default:
      check(false);  // kOk with an unknown type
  }

  const std::size_t len = documented_size(type);
  std::array<std::uint8_t, kMaxFrame> wire{};
  std::memcpy(wire.data(), p, len);
  bool reserved_zero = true;
  for (const Range& r : reserved_ranges(type)) {
    for (std::size_t i = r.from; i < r.to; ++i) {
      reserved_zero = reserved_zero && wire[i] == 0;
      wire[i] = 0;
    }
  }
  put_be32(wire.data() + len - 4, reference_crc(wire.data(), len - 4));
  std::array<std::uint8_t, kMaxFrame> encoded{};
  check(proxguard::encode_pxi(m, encoded) == len);
  check(std::memcmp(encoded.data(), wire.data(), len) == 0);
  if (reserved_zero) check(std::memcmp(encoded.data(), p, len) == 0);
}

// One decode_pxi_frame call on bytes[0, n), checked against the reference classifier.
PxiDecodeStatus decode_checked(const std::uint8_t* p, std::size_t n, PxiMessage& m, std::size_t& used) {
  used = 12345;
  const PxiDecodeStatus s = proxguard::decode_pxi_frame(std::span<const std::uint8_t>(p, n), m, &used);
  const Expected e = classify(p, n);
  check(used == e.consumed && used <= n);
  if (e.status != PxiDecodeStatus::kOk) {
    check(s == e.status);
  } else if (e.payload_errors == 0) {
    check(s == PxiDecodeStatus::kOk);
  } else {
    check(s != PxiDecodeStatus::kOk && (e.payload_errors & bit(s)) != 0);
  }
  if (s == PxiDecodeStatus::kOk) check_fields(m, p);
  return s;
}

struct Event {
  PxiDecodeStatus status;
  std::array<std::uint8_t, kMaxFrame> frame;  // re-encoded frame for kOk, zeros otherwise
};

Event make_event(PxiDecodeStatus s, const PxiMessage& m) {
  Event e{s, {}};
  if (s == PxiDecodeStatus::kOk) check(proxguard::encode_pxi(m, e.frame) > 0);
  return e;
}

bool same_event(const Event& a, const Event& b) { return a.status == b.status && a.frame == b.frame; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::vector<std::uint8_t> bytes(data + 1, data + size);
  const unsigned mode = data[0] & 3U;
  if (mode != 0) fix_up(bytes, mode);
  const std::size_t n = bytes.size();
  const std::uint8_t* b = bytes.data();

  // One-shot: decode at every resynchronisation point of the whole buffer.
  std::vector<Event> expected;
  std::uint64_t expected_skipped = 0;
  std::size_t pos = 0;
  while (pos < n) {
    if (!magic_at(b + pos, n - pos)) {
      ++pos;
      ++expected_skipped;
      continue;
    }
    PxiMessage m;
    std::size_t used = 0;
    const PxiDecodeStatus s = decode_checked(b + pos, n - pos, m, used);
    if (s == PxiDecodeStatus::kNeedMore) break;
    check(s != PxiDecodeStatus::kGarbage);  // a magic (prefix) is at pos
    expected.push_back(make_event(s, m));
    if (s != PxiDecodeStatus::kOk && used == 1) ++expected_skipped;
    pos += used;
  }
  if (n == 0) {
    PxiMessage m;
    std::size_t used = 0;
    check(decode_checked(b, 0, m, used) == PxiDecodeStatus::kNeedMore);
  }

  // Streaming, in chunks of 1..97 bytes whose sizes follow from the control byte.
  proxguard::PxiStreamDecoder decoder;
  std::vector<Event> streamed;
  std::size_t fed = 0;
  std::size_t chunk_seed = data[0];
  std::size_t guard = 0;
  const std::span<const std::uint8_t> input(b, n);
  while (fed < n) {
    const std::size_t chunk = std::min<std::size_t>(1 + chunk_seed % 97, n - fed);
    chunk_seed = chunk_seed * 31 + 7;
    std::span<const std::uint8_t> rest = input.subspan(fed, chunk);
    fed += chunk;
    while (!rest.empty()) {
      const std::size_t taken = decoder.feed(rest);
      rest = rest.subspan(taken);
      PxiMessage m;
      PxiDecodeStatus st;
      while ((st = decoder.poll(m)) != PxiDecodeStatus::kNeedMore) {
        check(++guard <= 4 * n + 16);  // every non-NeedMore result consumes at least one byte
        if (st != PxiDecodeStatus::kGarbage) streamed.push_back(make_event(st, m));
      }
      check(decoder.buffered() <= 2 * kMaxFrame);
      check(taken > 0 || rest.empty());  // after polling to NeedMore there is room again
    }
  }
  check(streamed.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) check(same_event(streamed[i], expected[i]));
  // Bytes left over: a partial frame or a magic prefix at the end, the same for both.
  check(decoder.buffered() == n - pos);
  check(decoder.skipped_bytes() == expected_skipped);
  return 0;
}
