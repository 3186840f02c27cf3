// PXI link protocol: CRC-32, big-endian encoders, single-frame and streaming decoders.
// See docs/pxi-protocol.md for the byte layout. Everything here is real-time safe.
#include "proxguard/protocol/pxi_protocol.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace proxguard {
namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

// Big-endian writer over a caller buffer whose size was checked beforehand.
class Writer {
 public:
  explicit Writer(std::uint8_t* p) : p_(p) {}
  void u8(std::uint8_t v) { *p_++ = v; }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v >> 8));
    u8(static_cast<std::uint8_t>(v));
  }
  void u32(std::uint32_t v) {
    u16(static_cast<std::uint16_t>(v >> 16));
    u16(static_cast<std::uint16_t>(v));
  }
  void u64(std::uint64_t v) {
    u32(static_cast<std::uint32_t>(v >> 32));
    u32(static_cast<std::uint32_t>(v));
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void zeros(std::size_t n) {
    std::memset(p_, 0, n);
    p_ += n;
  }
  void bytes(const void* src, std::size_t n) {
    std::memcpy(p_, src, n);
    p_ += n;
  }

 private:
  std::uint8_t* p_;
};

// Big-endian reader over a span whose size was checked beforehand.
class Reader {
 public:
  explicit Reader(const std::uint8_t* p) : p_(p) {}
  std::uint8_t u8() { return *p_++; }
  std::uint16_t u16() {
    const auto hi = static_cast<std::uint16_t>(u8());
    return static_cast<std::uint16_t>((hi << 8) | u8());
  }
  std::uint32_t u32() {
    const std::uint32_t hi = u16();
    return (hi << 16) | u16();
  }
  std::uint64_t u64() {
    const std::uint64_t hi = u32();
    return (hi << 32) | u32();
  }
  double f64() { return std::bit_cast<double>(u64()); }
  void skip(std::size_t n) { p_ += n; }
  void bytes(void* dst, std::size_t n) {
    std::memcpy(dst, p_, n);
    p_ += n;
  }

 private:
  const std::uint8_t* p_;
};

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(p[0]) << 8) | p[1]);
}

// Header + payload writer shared by all encoders: checks the buffer, writes the header, lets
// `body` write the payload and appends the CRC.
template <typename Body>
std::size_t encode_frame(const PxiHeader& header, PxiMessageType type, std::span<std::uint8_t> out,
                         Body&& body) noexcept {
  const std::size_t len = pxi_frame_bytes(type);
  if (len == 0 || out.size() < len) return 0;
  Writer w(out.data());
  w.bytes(kPxiMagic.data(), kPxiMagic.size());
  w.u16(header.version);
  w.u16(static_cast<std::uint16_t>(type));
  w.u16(static_cast<std::uint16_t>(len));
  w.u16(0);
  w.u32(header.sequence);
  w.u64(header.timestamp_ns);
  body(w);
  const std::uint32_t crc = crc32_ieee(out.first(len - kPxiCrcBytes));
  Writer tail(out.data() + len - kPxiCrcBytes);
  tail.u32(crc);
  return len;
}

void write_joints(Writer& w, const std::array<double, kPxiJointSlots>& a) {
  for (double v : a) w.f64(v);
}
void read_joints(Reader& r, std::array<double, kPxiJointSlots>& a) {
  for (double& v : a) v = r.f64();
}
bool all_finite(const std::array<double, kPxiJointSlots>& a) {
  return std::all_of(a.begin(), a.end(), [](double v) { return std::isfinite(v); });
}

bool is_magic_prefix(const std::uint8_t* p, std::size_t n) { return std::equal(p, p + n, kPxiMagic.begin()); }

}  // namespace

std::size_t pxi_frame_bytes(PxiMessageType type) noexcept {
  switch (type) {
    case PxiMessageType::kHello:
      return kPxiHelloBytes;
    case PxiMessageType::kCommand:
      return kPxiCommandBytes;
    case PxiMessageType::kJointState:
      return kPxiJointStateBytes;
    case PxiMessageType::kHeartbeat:
      return kPxiHeartbeatBytes;
    case PxiMessageType::kHold:
      return kPxiHoldBytes;
  }
  return 0;
}

std::uint32_t crc32_ieee(std::span<const std::uint8_t> bytes, std::uint32_t crc) noexcept {
  std::uint32_t c = ~crc;
  for (std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFU] ^ (c >> 8);
  return ~c;
}

std::size_t encode_pxi(const PxiHeader& header, const PxiHello& hello, std::span<std::uint8_t> out) noexcept {
  return encode_frame(header, PxiMessageType::kHello, out, [&](Writer& w) {
    w.u16(static_cast<std::uint16_t>(hello.role));
    w.u16(hello.joint_count);
    w.u32(hello.software_version);
    w.u32(hello.session_id);
    w.zeros(4);
    w.bytes(hello.name.data(), hello.name.size());
  });
}

std::size_t encode_pxi(const PxiHeader& header, const PxiCommand& command,
                       std::span<std::uint8_t> out) noexcept {
  if (command.joint_count > kPxiJointSlots) return 0;
  return encode_frame(header, PxiMessageType::kCommand, out, [&](Writer& w) {
    w.u8(static_cast<std::uint8_t>(command.mode));
    w.u8(command.joint_count);
    w.zeros(2);
    w.u32(command.session_id);
    w.u32(command.state_sequence);
    w.zeros(4);
    w.f64(command.segment_duration_s);
    w.u64(command.source_timestamp_ns);
    write_joints(w, command.position_rad);
    write_joints(w, command.velocity_rad_s);
  });
}

std::size_t encode_pxi(const PxiHeader& header, const PxiJointState& state,
                       std::span<std::uint8_t> out) noexcept {
  if (state.joint_count > kPxiJointSlots) return 0;
  return encode_frame(header, PxiMessageType::kJointState, out, [&](Writer& w) {
    w.u8(state.joint_count);
    w.zeros(1);
    w.u16(state.status);
    w.u32(state.session_id);
    w.u32(state.last_command_sequence);
    w.zeros(4);
    w.u64(state.measured_timestamp_ns);
    write_joints(w, state.position_rad);
    write_joints(w, state.velocity_rad_s);
  });
}

std::size_t encode_pxi(const PxiHeader& header, const PxiHeartbeat& heartbeat,
                       std::span<std::uint8_t> out) noexcept {
  return encode_frame(header, PxiMessageType::kHeartbeat, out, [&](Writer& w) {
    w.u32(heartbeat.session_id);
    w.zeros(4);
    w.u64(heartbeat.echo_timestamp_ns);
  });
}

std::size_t encode_pxi(const PxiHeader& header, const PxiHold& hold, std::span<std::uint8_t> out) noexcept {
  return encode_frame(header, PxiMessageType::kHold, out, [&](Writer& w) {
    w.u16(hold.reason);
    w.zeros(2);
    w.u32(hold.session_id);
  });
}

std::size_t encode_pxi(const PxiMessage& message, std::span<std::uint8_t> out) noexcept {
  switch (message.header.type) {
    case PxiMessageType::kHello:
      return encode_pxi(message.header, message.hello, out);
    case PxiMessageType::kCommand:
      return encode_pxi(message.header, message.command, out);
    case PxiMessageType::kJointState:
      return encode_pxi(message.header, message.joint_state, out);
    case PxiMessageType::kHeartbeat:
      return encode_pxi(message.header, message.heartbeat, out);
    case PxiMessageType::kHold:
      return encode_pxi(message.header, message.hold, out);
  }
  return 0;
}

std::string_view to_string(PxiDecodeStatus status) noexcept {
  switch (status) {
    case PxiDecodeStatus::kOk:
      return "ok";
    case PxiDecodeStatus::kNeedMore:
      return "need_more";
    case PxiDecodeStatus::kGarbage:
      return "garbage";
    case PxiDecodeStatus::kBadLength:
      return "bad_length";
    case PxiDecodeStatus::kBadCrc:
      return "bad_crc";
    case PxiDecodeStatus::kBadVersion:
      return "bad_version";
    case PxiDecodeStatus::kBadType:
      return "bad_type";
    case PxiDecodeStatus::kBadJointCount:
      return "bad_joint_count";
    case PxiDecodeStatus::kNonFinite:
      return "non_finite";
    case PxiDecodeStatus::kBadField:
      return "bad_field";
  }
  return "unknown";
}

PxiDecodeStatus decode_pxi_frame(std::span<const std::uint8_t> bytes, PxiMessage& out,
                                 std::size_t* frame_bytes) noexcept {
  std::size_t consumed = 1;  // what to skip on a frame-level error: resynchronise from the next byte
  auto result = [&](PxiDecodeStatus s) {
    if (frame_bytes != nullptr) *frame_bytes = consumed;
    return s;
  };
  const std::size_t n = bytes.size();
  if (n < kPxiMagic.size()) {
    consumed = 0;
    return result(is_magic_prefix(bytes.data(), n) ? PxiDecodeStatus::kNeedMore : PxiDecodeStatus::kGarbage);
  }
  if (!is_magic_prefix(bytes.data(), kPxiMagic.size())) return result(PxiDecodeStatus::kGarbage);
  if (n < 12) {
    consumed = 0;
    return result(PxiDecodeStatus::kNeedMore);
  }
  const std::size_t len = be16(bytes.data() + 8);
  if (len < kPxiHeaderBytes + kPxiCrcBytes || len > kPxiMaxFrameBytes)
    return result(PxiDecodeStatus::kBadLength);
  if (n < len) {
    consumed = 0;
    return result(PxiDecodeStatus::kNeedMore);
  }
  Reader crc_reader(bytes.data() + len - kPxiCrcBytes);
  if (crc_reader.u32() != crc32_ieee(bytes.first(len - kPxiCrcBytes)))
    return result(PxiDecodeStatus::kBadCrc);

  // From here on the frame is intact: errors consume the whole frame.
  consumed = len;
  Reader r(bytes.data() + kPxiMagic.size());
  PxiHeader header;
  header.version = r.u16();
  const std::uint16_t raw_type = r.u16();
  r.skip(4);  // length (checked above), reserved
  header.sequence = r.u32();
  header.timestamp_ns = r.u64();
  if (header.version != kPxiProtocolVersion) return result(PxiDecodeStatus::kBadVersion);
  header.type = static_cast<PxiMessageType>(raw_type);
  const std::size_t expected = pxi_frame_bytes(header.type);
  if (expected == 0) return result(PxiDecodeStatus::kBadType);
  if (expected != len) return result(PxiDecodeStatus::kBadLength);

  out.header = header;
  switch (header.type) {
    case PxiMessageType::kHello: {
      PxiHello& h = out.hello;
      const std::uint16_t role = r.u16();
      if (role != static_cast<std::uint16_t>(PxiRole::kController) &&
          role != static_cast<std::uint16_t>(PxiRole::kPxi)) {
        return result(PxiDecodeStatus::kBadField);
      }
      h.role = static_cast<PxiRole>(role);
      h.joint_count = r.u16();
      h.software_version = r.u32();
      h.session_id = r.u32();
      r.skip(4);
      r.bytes(h.name.data(), h.name.size());
      if (h.joint_count > kPxiJointSlots) return result(PxiDecodeStatus::kBadJointCount);
      break;
    }
    case PxiMessageType::kCommand: {
      PxiCommand& c = out.command;
      const std::uint8_t mode = r.u8();
      c.joint_count = r.u8();
      r.skip(2);
      c.session_id = r.u32();
      c.state_sequence = r.u32();
      r.skip(4);
      c.segment_duration_s = r.f64();
      c.source_timestamp_ns = r.u64();
      read_joints(r, c.position_rad);
      read_joints(r, c.velocity_rad_s);
      if (c.joint_count > kPxiJointSlots) return result(PxiDecodeStatus::kBadJointCount);
      if (!all_finite(c.position_rad) || !all_finite(c.velocity_rad_s) ||
          !std::isfinite(c.segment_duration_s)) {
        return result(PxiDecodeStatus::kNonFinite);
      }
      if (mode != static_cast<std::uint8_t>(PxiMode::kTrack) &&
          mode != static_cast<std::uint8_t>(PxiMode::kHold)) {
        return result(PxiDecodeStatus::kBadField);
      }
      c.mode = static_cast<PxiMode>(mode);
      if (c.mode == PxiMode::kTrack && !(c.segment_duration_s > 0.0))
        return result(PxiDecodeStatus::kBadField);
      break;
    }
    case PxiMessageType::kJointState: {
      PxiJointState& s = out.joint_state;
      s.joint_count = r.u8();
      r.skip(1);
      s.status = r.u16();
      s.session_id = r.u32();
      s.last_command_sequence = r.u32();
      r.skip(4);
      s.measured_timestamp_ns = r.u64();
      read_joints(r, s.position_rad);
      read_joints(r, s.velocity_rad_s);
      if (s.joint_count > kPxiJointSlots) return result(PxiDecodeStatus::kBadJointCount);
      if (!all_finite(s.position_rad) || !all_finite(s.velocity_rad_s))
        return result(PxiDecodeStatus::kNonFinite);
      break;
    }
    case PxiMessageType::kHeartbeat: {
      out.heartbeat.session_id = r.u32();
      r.skip(4);
      out.heartbeat.echo_timestamp_ns = r.u64();
      break;
    }
    case PxiMessageType::kHold: {
      out.hold.reason = r.u16();
      r.skip(2);
      out.hold.session_id = r.u32();
      break;
    }
  }
  return result(PxiDecodeStatus::kOk);
}

std::size_t PxiStreamDecoder::feed(std::span<const std::uint8_t> bytes) noexcept {
  const std::size_t n = std::min(bytes.size(), buf_.size() - size_);
  if (n > 0) std::memcpy(buf_.data() + size_, bytes.data(), n);
  size_ += n;
  return n;
}

void PxiStreamDecoder::consume(std::size_t n) noexcept {
  n = std::min(n, size_);
  if (n < size_) std::memmove(buf_.data(), buf_.data() + n, size_ - n);
  size_ -= n;
}

PxiDecodeStatus PxiStreamDecoder::poll(PxiMessage& out) noexcept {
  if (size_ == 0) return PxiDecodeStatus::kNeedMore;
  // Resynchronise: find the first position where a magic (or, at the end, a magic prefix) starts.
  std::size_t start = 0;
  while (start < size_) {
    const std::size_t avail = std::min(size_ - start, kPxiMagic.size());
    if (is_magic_prefix(buf_.data() + start, avail)) break;
    ++start;
  }
  if (start > 0) {
    consume(start);
    skipped_bytes_ += start;
    return PxiDecodeStatus::kGarbage;
  }
  std::size_t frame = 0;
  const PxiDecodeStatus s = decode_pxi_frame(std::span<const std::uint8_t>(buf_.data(), size_), out, &frame);
  if (s == PxiDecodeStatus::kNeedMore) return s;
  if (s != PxiDecodeStatus::kOk && frame == 1) ++skipped_bytes_;
  consume(frame);
  return s;
}

}  // namespace proxguard
