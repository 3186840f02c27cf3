// The binary protocol between proxguardd (TCP client) and the NI PXI trajectory generator (TCP
// server): the link of Section 4.1 of the paper, carrying joint targets every ~33 ms and joint
// states back. docs/pxi-protocol.md is the normative description (byte offsets for a LabVIEW
// implementation); this header is its C++ side.
// Every frame: a 24-byte header (magic "PXGD", version, type, length, sequence, timestamp), a
// payload of fixed size per message type, a CRC-32 trailer; all fields big-endian, doubles
// IEEE-754 binary64.
// Real-time safety: encoding and decoding are real-time safe (no allocation, no exception, no
// system call); they read and write caller-provided buffers only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "proxguard/core/types.hpp"

namespace proxguard {

inline constexpr std::array<std::uint8_t, 4> kPxiMagic{0x50, 0x58, 0x47, 0x44};  // "PXGD"
inline constexpr std::uint16_t kPxiProtocolVersion = 1;
inline constexpr std::size_t kPxiHeaderBytes = 24;
inline constexpr std::size_t kPxiCrcBytes = 4;
/// Joint slots in every command / joint-state frame (the frame size never depends on the robot).
inline constexpr int kPxiJointSlots = 8;
static_assert(kPxiJointSlots == kMaxJoints);

enum class PxiMessageType : std::uint16_t {
  kHello = 1,       ///< both ways, first frame of a connection
  kCommand = 2,     ///< client -> PXI: cubic segment target
  kJointState = 3,  ///< PXI -> client: measured state
  kHeartbeat = 4,   ///< both ways
  kHold = 5,        ///< client -> PXI: stop and hold the current position
};

/// Total frame length of each message type (header + payload + CRC).
inline constexpr std::size_t kPxiHelloBytes = 60;
inline constexpr std::size_t kPxiCommandBytes = 188;
inline constexpr std::size_t kPxiJointStateBytes = 180;
inline constexpr std::size_t kPxiHeartbeatBytes = 44;
inline constexpr std::size_t kPxiHoldBytes = 36;
inline constexpr std::size_t kPxiMaxFrameBytes = kPxiCommandBytes;

/// Expected frame length of `type`, 0 for an unknown type. Real-time safe.
[[nodiscard]] std::size_t pxi_frame_bytes(PxiMessageType type) noexcept;

/// Who sent a hello.
enum class PxiRole : std::uint16_t { kController = 1, kPxi = 2 };

/// Command modes.
enum class PxiMode : std::uint8_t {
  kTrack = 1,  ///< move along a cubic segment to (position, velocity) in segment_duration_s
  kHold = 2,   ///< hold the current position (targets ignored)
};

/// Joint-state status flags (bit mask).
namespace pxi_status {
inline constexpr std::uint16_t kHolding = 1U << 0;          ///< PXI holds position
inline constexpr std::uint16_t kHeartbeatLost = 1U << 1;    ///< hold because heartbeats stopped
inline constexpr std::uint16_t kLimitClamped = 1U << 2;     ///< a target was clamped to joint limits
inline constexpr std::uint16_t kMoving = 1U << 3;           ///< a segment is being executed
inline constexpr std::uint16_t kCommandRejected = 1U << 4;  ///< the last command was rejected (stale/bad)
}  // namespace pxi_status

struct PxiHeader {
  std::uint16_t version = kPxiProtocolVersion;
  PxiMessageType type = PxiMessageType::kHeartbeat;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp_ns = 0;
};

/// Payload of kHello (32 bytes).
struct PxiHello {
  PxiRole role = PxiRole::kController;
  std::uint16_t joint_count = 0;       ///< joints the sender drives / expects
  std::uint32_t software_version = 0;  ///< (major << 16) | (minor << 8) | patch
  std::uint32_t session_id = 0;        ///< PXI: id of this connection; controller: 0
  std::array<char, 16> name{};         ///< ASCII, zero padded
};

/// Payload of kCommand (160 bytes).
struct PxiCommand {
  PxiMode mode = PxiMode::kTrack;
  std::uint8_t joint_count = 0;
  std::uint32_t session_id = 0;      ///< the PXI's session id of this connection (from its hello)
  std::uint32_t state_sequence = 0;  ///< sequence of the PXI joint-state frame this command was computed from
  double segment_duration_s = 0.0;   ///< > 0 for kTrack
  std::uint64_t source_timestamp_ns = 0;  ///< host receipt time of the sensor frame behind it (latency)
  std::array<double, kPxiJointSlots> position_rad{};
  std::array<double, kPxiJointSlots> velocity_rad_s{};
};

/// Payload of kJointState (152 bytes).
struct PxiJointState {
  std::uint8_t joint_count = 0;
  std::uint16_t status = 0;  ///< pxi_status bits
  std::uint32_t session_id = 0;
  std::uint32_t last_command_sequence = 0;  ///< sequence of the last command applied (0 = none)
  std::uint64_t measured_timestamp_ns = 0;  ///< PXI clock at measurement
  std::array<double, kPxiJointSlots> position_rad{};
  std::array<double, kPxiJointSlots> velocity_rad_s{};
};

/// Payload of kHeartbeat (16 bytes).
struct PxiHeartbeat {
  std::uint32_t session_id = 0;
  std::uint64_t echo_timestamp_ns = 0;  ///< header timestamp of the last frame received from the peer
};

/// Payload of kHold (8 bytes).
struct PxiHold {
  std::uint16_t reason = 0;  ///< free-form code for the log (see PxiHoldReason)
  std::uint32_t session_id = 0;
};

enum class PxiHoldReason : std::uint16_t { kOperator = 1, kDeadline = 2, kShutdown = 3, kFault = 4 };

/// One decoded frame: header plus the payload member selected by header.type (the other payload
/// members keep their defaults). Trivially copyable, fixed size.
struct PxiMessage {
  PxiHeader header;
  PxiHello hello;
  PxiCommand command;
  PxiJointState joint_state;
  PxiHeartbeat heartbeat;
  PxiHold hold;
};

/// CRC-32/IEEE (reflected, polynomial 0xEDB88320, init and final xor 0xFFFFFFFF), identical to
/// zlib's crc32(). `crc` continues a previous result (0 to start). Real-time safe.
[[nodiscard]] std::uint32_t crc32_ieee(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) noexcept;

/// Encoders: write one frame into `out` and return its length, or 0 when `out` is too small or
/// joint_count > kPxiJointSlots. Values are written as given (no finiteness check, so the
/// simulator can inject faults). Unused joint slots are written as given too (send zeros).
/// Real-time safe.
std::size_t encode_pxi(const PxiHeader& header, const PxiHello& hello, std::span<std::uint8_t> out) noexcept;
std::size_t encode_pxi(const PxiHeader& header, const PxiCommand& command,
                       std::span<std::uint8_t> out) noexcept;
std::size_t encode_pxi(const PxiHeader& header, const PxiJointState& state,
                       std::span<std::uint8_t> out) noexcept;
std::size_t encode_pxi(const PxiHeader& header, const PxiHeartbeat& heartbeat,
                       std::span<std::uint8_t> out) noexcept;
std::size_t encode_pxi(const PxiHeader& header, const PxiHold& hold, std::span<std::uint8_t> out) noexcept;
/// Encodes the payload selected by message.header.type (0 for an unknown type). Real-time safe.
std::size_t encode_pxi(const PxiMessage& message, std::span<std::uint8_t> out) noexcept;

/// Result of decoding. Errors are distinct so the link can count them by kind.
enum class PxiDecodeStatus : std::uint8_t {
  kOk = 0,
  kNeedMore,       ///< not a whole frame yet (streaming decoder: feed more bytes)
  kGarbage,        ///< bytes before a magic were skipped
  kBadLength,      ///< length field out of range, or not the length of its message type
  kBadCrc,         ///< CRC mismatch (corruption or truncated frame): resynchronised
  kBadVersion,     ///< intact frame of another protocol version
  kBadType,        ///< intact frame of an unknown message type
  kBadJointCount,  ///< joint_count > kPxiJointSlots
  kNonFinite,      ///< NaN or Inf in a joint value or the segment duration
  kBadField,       ///< an enum or range rule broken (mode, role, segment duration <= 0)
};
inline constexpr int kPxiDecodeStatusCount = 10;

/// Short stable name ("bad_crc", ...) for logs and counters. Real-time safe.
[[nodiscard]] std::string_view to_string(PxiDecodeStatus status) noexcept;

/// Decodes exactly one frame starting at bytes[0] (no resynchronisation). kNeedMore when bytes
/// is shorter than the frame; kGarbage when bytes[0..4) is not the magic. Never reads past
/// bytes.size(). Real-time safe.
[[nodiscard]] PxiDecodeStatus decode_pxi_frame(std::span<const std::uint8_t> bytes, PxiMessage& out,
                                               std::size_t* frame_bytes = nullptr) noexcept;

/// Streaming decoder for a TCP byte stream: takes arbitrary chunks, finds frames by magic,
/// rejects bad frames with distinct codes and resynchronises by skipping to the next magic.
/// Fixed internal buffer (2 x kPxiMaxFrameBytes), no allocation, never throws. Single thread.
///
/// Usage:
///   while (!chunk.empty()) {
///     chunk = chunk.subspan(decoder.feed(chunk));
///     PxiDecodeStatus s;
///     while ((s = decoder.poll(msg)) != PxiDecodeStatus::kNeedMore) handle(s, msg);
///   }
class PxiStreamDecoder {
 public:
  /// Copies as many bytes as fit into the buffer; returns how many were taken. Real-time safe.
  std::size_t feed(std::span<const std::uint8_t> bytes) noexcept;

  /// Next event: kOk with `out` filled, an error (the offending bytes are consumed), or
  /// kNeedMore when the buffered bytes hold no complete frame. Real-time safe.
  [[nodiscard]] PxiDecodeStatus poll(PxiMessage& out) noexcept;

  /// Drops buffered bytes (after a reconnect). Real-time safe.
  void reset() noexcept { size_ = 0; }

  [[nodiscard]] std::size_t buffered() const noexcept { return size_; }
  /// Total bytes skipped while resynchronising (garbage and rejected frames' first bytes).
  [[nodiscard]] std::uint64_t skipped_bytes() const noexcept { return skipped_bytes_; }

 private:
  void consume(std::size_t n) noexcept;

  std::array<std::uint8_t, 2 * kPxiMaxFrameBytes> buf_{};
  std::size_t size_ = 0;
  std::uint64_t skipped_bytes_ = 0;
};

}  // namespace proxguard
