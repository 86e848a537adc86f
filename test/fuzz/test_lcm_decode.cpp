// lcm-gen's C++ decoders (LCM 1.4) throw std::length_error on a string whose length prefix is 0
// or negative (they check it only against the buffer's end): decodeUntrusted turns that into a
// malformed message, so one forged field cannot end a subscriber.
#include <stride/runtime/lcm_decode.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/timing_samples_t.hpp>

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <vector>

using stride::runtime::decodeUntrusted;

namespace {

std::vector<std::uint8_t> encodedDepth() {
  stride_lcm::depth_points_t d{};
  d.seq = 7;
  d.sensor_name = "front";
  d.n_points = 2;
  d.points.assign(2, {0.f, 0.f, 1.f});
  std::vector<std::uint8_t> b(static_cast<size_t>(d.getEncodedSize()));
  d.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

// The string's int32 length prefix follows the fingerprint, utime and seq (big endian).
void setNameLength(std::vector<std::uint8_t>* b, std::int32_t len) {
  const auto u = static_cast<std::uint32_t>(len);
  for (int k = 0; k < 4; ++k) (*b)[24 + static_cast<size_t>(k)] = static_cast<std::uint8_t>(u >> (24 - 8 * k));
}

}  // namespace

TEST(LcmDecode, ValidMessagesDecode) {
  const auto b = encodedDepth();
  stride_lcm::depth_points_t d;
  EXPECT_EQ(decodeUntrusted(&d, b.data(), static_cast<int>(b.size())), static_cast<int>(b.size()));
  EXPECT_EQ(d.sensor_name, "front");
  EXPECT_EQ(d.seq, 7);
}

TEST(LcmDecode, ForgedStringLengthsThrowInTheGeneratedDecoderAndAreMalformedHere) {
  for (std::int32_t len : {0, -1, -1000000}) {
    auto b = encodedDepth();
    setNameLength(&b, len);
    stride_lcm::depth_points_t d;
    EXPECT_THROW(d.decode(b.data(), 0, static_cast<int>(b.size())), std::length_error) << len;
    EXPECT_LT(decodeUntrusted(&d, b.data(), static_cast<int>(b.size())), 0) << len;
  }
  // Too long for the buffer: the generated check catches that one.
  auto b = encodedDepth();
  setNameLength(&b, 1 << 30);
  stride_lcm::depth_points_t d;
  EXPECT_LT(decodeUntrusted(&d, b.data(), static_cast<int>(b.size())), 0);
}

TEST(LcmDecode, TruncatedMessagesAreMalformed) {
  const auto full = encodedDepth();
  for (size_t n = 0; n < full.size(); ++n) {
    stride_lcm::depth_points_t d;
    EXPECT_LT(decodeUntrusted(&d, full.data(), static_cast<int>(n)), 0) << n;
  }
  stride_lcm::timing_samples_t t;
  EXPECT_LT(decodeUntrusted(&t, full.data(), static_cast<int>(full.size())), 0) << "another type's fingerprint";
}
