// Tests of the PXI protocol: CRC-32 known vectors, byte-exact frames (expected bytes written by
// hand from docs/pxi-protocol.md; the CRC trailers cross-checked with zlib.crc32), validation
// error codes, and seeded random round trips through the streaming decoder with random chunk
// sizes, garbage and corruption.
#include "proxguard/protocol/pxi_protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <span>
#include <string_view>
#include <vector>

namespace proxguard {
namespace {

std::span<const std::uint8_t> as_bytes(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

TEST(Crc32, KnownVectors) {
  EXPECT_EQ(crc32_ieee(as_bytes("123456789")), 0xCBF43926U);
  EXPECT_EQ(crc32_ieee(as_bytes("")), 0x00000000U);
  EXPECT_EQ(crc32_ieee(as_bytes("a")), 0xE8B7BE43U);
  EXPECT_EQ(crc32_ieee(as_bytes("The quick brown fox jumps over the lazy dog")), 0x414FA339U);
}

TEST(Crc32, ContinuesAcrossChunks) {
  const auto whole = as_bytes("123456789");
  EXPECT_EQ(crc32_ieee(whole.subspan(4), crc32_ieee(whole.first(4))), 0xCBF43926U);
}

TEST(PxiProtocol, FrameSizesAreFixedPerType) {
  EXPECT_EQ(pxi_frame_bytes(PxiMessageType::kHello), 60U);
  EXPECT_EQ(pxi_frame_bytes(PxiMessageType::kCommand), 188U);
  EXPECT_EQ(pxi_frame_bytes(PxiMessageType::kJointState), 180U);
  EXPECT_EQ(pxi_frame_bytes(PxiMessageType::kHeartbeat), 44U);
  EXPECT_EQ(pxi_frame_bytes(PxiMessageType::kHold), 36U);
  EXPECT_EQ(pxi_frame_bytes(static_cast<PxiMessageType>(9)), 0U);
}

// Hello from the PXI, written out byte by byte.
const std::vector<std::uint8_t> kHelloBytes = {
    0x50, 0x58, 0x47, 0x44,                          // magic "PXGD"
    0x00, 0x01,                                      // version 1
    0x00, 0x01,                                      // type hello
    0x00, 0x3C,                                      // length 60
    0x00, 0x00,                                      // reserved
    0x00, 0x00, 0x00, 0x01,                          // sequence 1
    0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08,  // timestamp_ns
    0x00, 0x02,                                      // role PXI
    0x00, 0x06,                                      // joint_count 6
    0x00, 0x01, 0x02, 0x03,                          // software version 1.2.3
    0xDE, 0xAD, 0xBE, 0xEF,                          // session id
    0x00, 0x00, 0x00, 0x00,                          // reserved
    'p',  'x',  'i',  '-',  's',  'i',  'm',  0x00,  // name
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  //
    0x3F, 0xD9, 0xB4, 0x32,                          // crc32 (zlib.crc32 of bytes 0..55)
};

PxiMessage hello_message() {
  PxiMessage m;
  m.header.type = PxiMessageType::kHello;
  m.header.sequence = 1;
  m.header.timestamp_ns = 0x0102030405060708ULL;
  m.hello.role = PxiRole::kPxi;
  m.hello.joint_count = 6;
  m.hello.software_version = 0x00010203;
  m.hello.session_id = 0xDEADBEEF;
  std::memcpy(m.hello.name.data(), "pxi-sim", 7);
  return m;
}

// Command with two joints: positions (1, -2), velocities (0.5, 0.25), segment 0.125 s.
const std::vector<std::uint8_t> kCommandBytes = {
    0x50, 0x58, 0x47, 0x44,                                                  // magic
    0x00, 0x01,                                                              // version 1
    0x00, 0x02,                                                              // type command
    0x00, 0xBC,                                                              // length 188
    0x00, 0x00,                                                              // reserved
    0x00, 0x00, 0x00, 0x10,                                                  // sequence 16
    0x00, 0x00, 0x00, 0x00, 0x3B, 0x9A, 0xCA, 0x00,                          // timestamp 1e9 ns
    0x01,                                                                    // mode track
    0x02,                                                                    // joint_count 2
    0x00, 0x00,                                                              // reserved
    0x00, 0x00, 0x00, 0x07,                                                  // session id 7
    0x00, 0x00, 0x00, 0x2A,                                                  // state sequence 42
    0x00, 0x00, 0x00, 0x00,                                                  // reserved
    0x3F, 0xC0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // segment 0.125 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x99,                          // source timestamp
    0x3F, 0xF0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // position[0] = 1.0
    0xC0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // position[1] = -2.0
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  // position[2..7] = 0
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  //
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  //
    0x3F, 0xE0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // velocity[0] = 0.5
    0x3F, 0xD0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // velocity[1] = 0.25
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  // velocity[2..7] = 0
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  //
    0,    0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0, 0, 0,  //
    0x3B, 0xB6, 0xAF, 0x98,                                                  // crc32
};

PxiMessage command_message() {
  PxiMessage m;
  m.header.type = PxiMessageType::kCommand;
  m.header.sequence = 16;
  m.header.timestamp_ns = 1'000'000'000ULL;
  m.command.mode = PxiMode::kTrack;
  m.command.joint_count = 2;
  m.command.session_id = 7;
  m.command.state_sequence = 42;
  m.command.segment_duration_s = 0.125;
  m.command.source_timestamp_ns = 0x99;
  m.command.position_rad[0] = 1.0;
  m.command.position_rad[1] = -2.0;
  m.command.velocity_rad_s[0] = 0.5;
  m.command.velocity_rad_s[1] = 0.25;
  return m;
}

TEST(PxiProtocol, HelloIsByteExact) {
  ASSERT_EQ(kHelloBytes.size(), kPxiHelloBytes);
  std::vector<std::uint8_t> out(256, 0xAA);
  const std::size_t n = encode_pxi(hello_message(), out);
  ASSERT_EQ(n, kPxiHelloBytes);
  EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<long>(n)), kHelloBytes);
  EXPECT_EQ(out[n], 0xAA) << "wrote past the frame";

  PxiMessage m;
  std::size_t used = 0;
  ASSERT_EQ(decode_pxi_frame(kHelloBytes, m, &used), PxiDecodeStatus::kOk);
  EXPECT_EQ(used, kPxiHelloBytes);
  EXPECT_EQ(m.header.type, PxiMessageType::kHello);
  EXPECT_EQ(m.header.sequence, 1U);
  EXPECT_EQ(m.header.timestamp_ns, 0x0102030405060708ULL);
  EXPECT_EQ(m.hello.role, PxiRole::kPxi);
  EXPECT_EQ(m.hello.joint_count, 6);
  EXPECT_EQ(m.hello.software_version, 0x00010203U);
  EXPECT_EQ(m.hello.session_id, 0xDEADBEEFU);
  EXPECT_STREQ(m.hello.name.data(), "pxi-sim");
}

TEST(PxiProtocol, CommandIsByteExact) {
  ASSERT_EQ(kCommandBytes.size(), kPxiCommandBytes);
  std::vector<std::uint8_t> out(kPxiCommandBytes);
  ASSERT_EQ(encode_pxi(command_message(), out), kPxiCommandBytes);
  EXPECT_EQ(out, kCommandBytes);

  PxiMessage m;
  ASSERT_EQ(decode_pxi_frame(kCommandBytes, m), PxiDecodeStatus::kOk);
  EXPECT_EQ(m.header.sequence, 16U);
  EXPECT_EQ(m.command.mode, PxiMode::kTrack);
  EXPECT_EQ(m.command.joint_count, 2);
  EXPECT_EQ(m.command.session_id, 7U);
  EXPECT_EQ(m.command.state_sequence, 42U);
  EXPECT_EQ(m.command.segment_duration_s, 0.125);
  EXPECT_EQ(m.command.source_timestamp_ns, 0x99U);
  EXPECT_EQ(m.command.position_rad[1], -2.0);
  EXPECT_EQ(m.command.velocity_rad_s[1], 0.25);
}

TEST(PxiProtocol, EncoderRefusesSmallBuffersAndTooManyJoints) {
  std::vector<std::uint8_t> out(kPxiCommandBytes - 1);
  EXPECT_EQ(encode_pxi(command_message(), out), 0U);
  PxiMessage m = command_message();
  m.command.joint_count = 9;
  std::vector<std::uint8_t> big(512);
  EXPECT_EQ(encode_pxi(m, big), 0U);
}

// Re-encodes `bytes` after `edit` with a valid CRC, so a test can target one rule.
std::vector<std::uint8_t> with_valid_crc(std::vector<std::uint8_t> bytes) {
  const std::uint32_t crc = crc32_ieee(std::span<const std::uint8_t>(bytes).first(bytes.size() - 4));
  for (int i = 0; i < 4; ++i)
    bytes[bytes.size() - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
  return bytes;
}

PxiDecodeStatus decode(const std::vector<std::uint8_t>& bytes) {
  PxiMessage m;
  return decode_pxi_frame(bytes, m);
}

TEST(PxiProtocol, ValidationErrorsAreDistinct) {
  auto b = kCommandBytes;
  b[100] ^= 0x01;
  EXPECT_EQ(decode(b), PxiDecodeStatus::kBadCrc);

  b = kCommandBytes;
  b[5] = 2;  // version 2
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadVersion);

  b = kCommandBytes;
  b[7] = 9;  // unknown type
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadType);

  b = kHelloBytes;
  b[7] = 2;  // claims to be a command but has hello length
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadLength);

  b = kCommandBytes;
  b[8] = 0x10;  // length 4284: out of range
  EXPECT_EQ(decode(b), PxiDecodeStatus::kBadLength);

  b = kCommandBytes;
  b[25] = 9;  // joint_count 9
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadJointCount);

  b = kCommandBytes;
  b[24] = 3;  // mode 3
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadField);

  b = kHelloBytes;
  b[25] = 7;  // role 7
  EXPECT_EQ(decode(with_valid_crc(b)), PxiDecodeStatus::kBadField);

  b = kCommandBytes;
  b[0] = 'Q';
  EXPECT_EQ(decode(b), PxiDecodeStatus::kGarbage);

  EXPECT_EQ(decode(std::vector<std::uint8_t>(kCommandBytes.begin(), kCommandBytes.begin() + 100)),
            PxiDecodeStatus::kNeedMore);
}

TEST(PxiProtocol, NonFiniteJointValuesAreRejected) {
  std::vector<std::uint8_t> out(kPxiMaxFrameBytes);
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    PxiMessage m = command_message();
    m.command.velocity_rad_s[7] = bad;
    ASSERT_GT(encode_pxi(m, out), 0U);
    EXPECT_EQ(decode(out), PxiDecodeStatus::kNonFinite);

    m = command_message();
    m.command.segment_duration_s = bad;
    ASSERT_GT(encode_pxi(m, out), 0U);
    EXPECT_EQ(decode(out), PxiDecodeStatus::kNonFinite);

    PxiMessage s;
    s.header.type = PxiMessageType::kJointState;
    s.joint_state.joint_count = 3;
    s.joint_state.position_rad[2] = bad;
    ASSERT_GT(encode_pxi(s, out), 0U);
    EXPECT_EQ(decode(out), PxiDecodeStatus::kNonFinite);
  }
  PxiMessage m = command_message();
  m.command.segment_duration_s = 0.0;
  ASSERT_GT(encode_pxi(m, out), 0U);
  EXPECT_EQ(decode(out), PxiDecodeStatus::kBadField);
}

// ---- seeded random messages ----

PxiMessage random_message(std::mt19937_64& rng, std::uint32_t sequence) {
  std::uniform_int_distribution<int> type_dist(1, 5);
  std::uniform_real_distribution<double> val(-4.0, 4.0);
  std::uniform_int_distribution<int> joints(0, kPxiJointSlots);
  PxiMessage m;
  m.header.type = static_cast<PxiMessageType>(type_dist(rng));
  m.header.sequence = sequence;
  m.header.timestamp_ns = rng();
  switch (m.header.type) {
    case PxiMessageType::kHello:
      m.hello.role = (rng() & 1U) != 0 ? PxiRole::kPxi : PxiRole::kController;
      m.hello.joint_count = static_cast<std::uint16_t>(joints(rng));
      m.hello.software_version = static_cast<std::uint32_t>(rng());
      m.hello.session_id = static_cast<std::uint32_t>(rng());
      for (char& c : m.hello.name) c = static_cast<char>('a' + rng() % 26);
      break;
    case PxiMessageType::kCommand:
      m.command.mode = (rng() & 1U) != 0 ? PxiMode::kTrack : PxiMode::kHold;
      m.command.joint_count = static_cast<std::uint8_t>(joints(rng));
      m.command.session_id = static_cast<std::uint32_t>(rng());
      m.command.state_sequence = static_cast<std::uint32_t>(rng());
      m.command.segment_duration_s = 0.001 + std::abs(val(rng));
      m.command.source_timestamp_ns = rng();
      for (double& v : m.command.position_rad) v = val(rng);
      for (double& v : m.command.velocity_rad_s) v = val(rng);
      break;
    case PxiMessageType::kJointState:
      m.joint_state.joint_count = static_cast<std::uint8_t>(joints(rng));
      m.joint_state.status = static_cast<std::uint16_t>(rng());
      m.joint_state.session_id = static_cast<std::uint32_t>(rng());
      m.joint_state.last_command_sequence = static_cast<std::uint32_t>(rng());
      m.joint_state.measured_timestamp_ns = rng();
      for (double& v : m.joint_state.position_rad) v = val(rng);
      for (double& v : m.joint_state.velocity_rad_s) v = val(rng);
      break;
    case PxiMessageType::kHeartbeat:
      m.heartbeat.session_id = static_cast<std::uint32_t>(rng());
      m.heartbeat.echo_timestamp_ns = rng();
      break;
    case PxiMessageType::kHold:
      m.hold.reason = static_cast<std::uint16_t>(rng());
      m.hold.session_id = static_cast<std::uint32_t>(rng());
      break;
  }
  return m;
}

void expect_same(const PxiMessage& a, const PxiMessage& b) {
  ASSERT_EQ(a.header.type, b.header.type);
  EXPECT_EQ(a.header.sequence, b.header.sequence);
  EXPECT_EQ(a.header.timestamp_ns, b.header.timestamp_ns);
  EXPECT_EQ(a.header.version, b.header.version);
  switch (a.header.type) {
    case PxiMessageType::kHello:
      EXPECT_EQ(a.hello.role, b.hello.role);
      EXPECT_EQ(a.hello.joint_count, b.hello.joint_count);
      EXPECT_EQ(a.hello.software_version, b.hello.software_version);
      EXPECT_EQ(a.hello.session_id, b.hello.session_id);
      EXPECT_EQ(a.hello.name, b.hello.name);
      break;
    case PxiMessageType::kCommand:
      EXPECT_EQ(a.command.mode, b.command.mode);
      EXPECT_EQ(a.command.joint_count, b.command.joint_count);
      EXPECT_EQ(a.command.session_id, b.command.session_id);
      EXPECT_EQ(a.command.state_sequence, b.command.state_sequence);
      EXPECT_EQ(a.command.segment_duration_s, b.command.segment_duration_s);
      EXPECT_EQ(a.command.source_timestamp_ns, b.command.source_timestamp_ns);
      EXPECT_EQ(a.command.position_rad, b.command.position_rad);
      EXPECT_EQ(a.command.velocity_rad_s, b.command.velocity_rad_s);
      break;
    case PxiMessageType::kJointState:
      EXPECT_EQ(a.joint_state.joint_count, b.joint_state.joint_count);
      EXPECT_EQ(a.joint_state.status, b.joint_state.status);
      EXPECT_EQ(a.joint_state.session_id, b.joint_state.session_id);
      EXPECT_EQ(a.joint_state.last_command_sequence, b.joint_state.last_command_sequence);
      EXPECT_EQ(a.joint_state.measured_timestamp_ns, b.joint_state.measured_timestamp_ns);
      EXPECT_EQ(a.joint_state.position_rad, b.joint_state.position_rad);
      EXPECT_EQ(a.joint_state.velocity_rad_s, b.joint_state.velocity_rad_s);
      break;
    case PxiMessageType::kHeartbeat:
      EXPECT_EQ(a.heartbeat.session_id, b.heartbeat.session_id);
      EXPECT_EQ(a.heartbeat.echo_timestamp_ns, b.heartbeat.echo_timestamp_ns);
      break;
    case PxiMessageType::kHold:
      EXPECT_EQ(a.hold.reason, b.hold.reason);
      EXPECT_EQ(a.hold.session_id, b.hold.session_id);
      break;
  }
}

// Feeds `stream` to a decoder in random chunks; collects decoded messages and error counts.
struct StreamResult {
  std::vector<PxiMessage> messages;
  std::array<int, kPxiDecodeStatusCount> counts{};
};

StreamResult decode_stream(const std::vector<std::uint8_t>& stream, std::mt19937_64& rng) {
  StreamResult res;
  PxiStreamDecoder dec;
  std::uniform_int_distribution<std::size_t> chunk_dist(1, 300);
  std::size_t pos = 0;
  PxiMessage m;
  while (pos < stream.size()) {
    const std::size_t chunk = std::min(chunk_dist(rng), stream.size() - pos);
    std::span<const std::uint8_t> rest(stream.data() + pos, chunk);
    pos += chunk;
    while (!rest.empty()) {
      rest = rest.subspan(dec.feed(rest));
      PxiDecodeStatus s;
      while ((s = dec.poll(m)) != PxiDecodeStatus::kNeedMore) {
        ++res.counts[static_cast<std::size_t>(s)];
        if (s == PxiDecodeStatus::kOk) res.messages.push_back(m);
      }
    }
  }
  return res;
}

TEST(PxiStreamDecoder, RandomMessagesRoundTripInRandomChunks) {
  std::mt19937_64 rng(20261213);
  std::vector<PxiMessage> sent;
  std::vector<std::uint8_t> stream;
  std::vector<std::uint8_t> buf(kPxiMaxFrameBytes);
  for (std::uint32_t i = 1; i <= 3000; ++i) {
    sent.push_back(random_message(rng, i));
    const std::size_t n = encode_pxi(sent.back(), buf);
    ASSERT_EQ(n, pxi_frame_bytes(sent.back().header.type));
    stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));
  }
  const StreamResult res = decode_stream(stream, rng);
  ASSERT_EQ(res.messages.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) expect_same(sent[i], res.messages[i]);
  EXPECT_EQ(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kOk)], 3000);
  EXPECT_EQ(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kBadCrc)], 0);
  EXPECT_EQ(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kGarbage)], 0);
}

TEST(PxiStreamDecoder, ResynchronisesAfterGarbageAndTruncation) {
  std::vector<std::uint8_t> stream = {0x00, 0x50, 0x58, 0x47, 0x13, 0xFF};  // includes a false magic prefix
  stream.insert(stream.end(), kHelloBytes.begin(), kHelloBytes.end());
  stream.insert(stream.end(), kCommandBytes.begin(), kCommandBytes.begin() + 70);  // truncated command
  stream.insert(stream.end(), kCommandBytes.begin(), kCommandBytes.end());
  stream.insert(stream.end(), {'P', 'X', 'G'});
  stream.insert(stream.end(), kHelloBytes.begin(), kHelloBytes.end());
  std::mt19937_64 rng(5);
  const StreamResult res = decode_stream(stream, rng);
  ASSERT_EQ(res.messages.size(), 3U);
  EXPECT_EQ(res.messages[0].header.type, PxiMessageType::kHello);
  EXPECT_EQ(res.messages[1].header.type, PxiMessageType::kCommand);
  EXPECT_EQ(res.messages[1].command.state_sequence, 42U);
  EXPECT_EQ(res.messages[2].header.type, PxiMessageType::kHello);
  EXPECT_GE(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kBadCrc)], 1);  // the truncated one
  EXPECT_GE(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kGarbage)], 1);
}

// Random corruption (bit flips, dropped bytes, inserted bytes) at random positions: every frame
// touched by corruption is rejected or resynchronised past; every decoded frame is one that was
// sent, intact, in order; untouched frames far from corruption survive.
TEST(PxiStreamDecoder, RandomCorruptionIsDetectedOrResynchronised) {
  std::mt19937_64 rng(777);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<PxiMessage> sent;
    std::vector<std::uint8_t> stream;
    std::vector<bool> touched;  // per frame
    std::vector<std::uint8_t> buf(kPxiMaxFrameBytes);
    for (std::uint32_t i = 1; i <= 200; ++i) {
      sent.push_back(random_message(rng, i));
      std::size_t n = encode_pxi(sent.back(), buf);
      bool t = false;
      const int kind = static_cast<int>(rng() % 10);
      if (kind == 0) {  // flip one bit
        buf[rng() % n] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
        t = true;
      } else if (kind == 1) {  // truncate
        n = 1 + rng() % (n - 1);
        t = true;
      }
      stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));
      if (kind == 2) {  // garbage after the frame
        const std::size_t g = 1 + rng() % 40;
        for (std::size_t k = 0; k < g; ++k) stream.push_back(static_cast<std::uint8_t>(rng()));
      }
      touched.push_back(t);
    }
    const StreamResult res = decode_stream(stream, rng);
    // Every decoded message equals a sent message, in increasing sequence order.
    std::uint32_t last_seq = 0;
    for (const PxiMessage& m : res.messages) {
      ASSERT_GT(m.header.sequence, last_seq) << "trial " << trial;
      ASSERT_LE(m.header.sequence, sent.size());
      const PxiMessage& orig = sent[m.header.sequence - 1];
      ASSERT_FALSE(touched[m.header.sequence - 1]) << "a corrupted frame was accepted, trial " << trial;
      expect_same(orig, m);
      last_seq = m.header.sequence;
    }
    // Most untouched frames come through (a corrupt length field may swallow a neighbour).
    int untouched = 0;
    for (bool t : touched) untouched += t ? 0 : 1;
    EXPECT_GE(static_cast<int>(res.messages.size()), untouched * 8 / 10) << "trial " << trial;
  }
}

TEST(PxiStreamDecoder, SurvivesPureNoise) {
  std::mt19937_64 rng(99);
  std::vector<std::uint8_t> noise(200'000);
  for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  // Sprinkle magics so the decoder exercises the length/CRC paths.
  for (std::size_t i = 0; i + 4 < noise.size(); i += 997) std::memcpy(&noise[i], kPxiMagic.data(), 4);
  const StreamResult res = decode_stream(noise, rng);
  EXPECT_TRUE(res.messages.empty());
  EXPECT_GT(res.counts[static_cast<std::size_t>(PxiDecodeStatus::kGarbage)], 0);
}

TEST(PxiProtocol, StatusNamesAreDistinct) {
  std::vector<std::string_view> names;
  for (int i = 0; i < kPxiDecodeStatusCount; ++i) names.push_back(to_string(static_cast<PxiDecodeStatus>(i)));
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_NE(names[i], "unknown");
    for (std::size_t j = i + 1; j < names.size(); ++j) EXPECT_NE(names[i], names[j]);
  }
}

}  // namespace
}  // namespace proxguard
