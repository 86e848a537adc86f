#pragma once
// Decoding LCM messages from an untrusted network. lcm-gen's C++ decoders (LCM 1.4) check a
// string's length prefix only against the buffer's end: a length of 0 or below makes
// std::string::assign(ptr, len - 1) throw std::length_error, and out of a typed lcm-cpp
// handler that ends the process (std::terminate). One forged 4-byte field is enough
// (test/fuzz/test_lcm_decode.cpp). Every stride subscriber of a type with a string
// (depth_points_t, timing_stats_t, timing_samples_t, solver_stats_t) should subscribe raw and
// decode with this.

#include <exception>

namespace stride::runtime {

// msg->decode(data, 0, size), with any exception turned into -1 (malformed). Returns the
// decoder's result: bytes read, or < 0 if the message is malformed.
template <typename Msg>
int decodeUntrusted(Msg* msg, const void* data, int size) noexcept {
  try {
    return msg->decode(data, 0, size);
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace stride::runtime
