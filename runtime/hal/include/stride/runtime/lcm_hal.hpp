#pragma once
// The HAL over LCM: robot_state_t in on STRIDE_STATE, joint_command_t out on STRIDE_COMMAND
// (channel names from stride_lcm/channels.hpp). Single-threaded: read() and write() are called
// from the WBC thread; messages are handled inside read(). No C++ allocation per frame (LCM's C
// internals and its receive thread are LCM's).

#include <stride/runtime/hal.hpp>

#include <memory>
#include <string>
#include <vector>

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace stride::runtime {

inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

class LcmHal final : public Hal {
 public:
  // Throws std::runtime_error if LCM cannot start on the URL. `clock` stamps commands and
  // receptions and serves the staleness check; it must outlive the HAL.
  LcmHal(const std::string& lcm_url, const FrameCheckOptions& options, const RuntimeClock* clock);
  ~LcmHal() override;

  ReadStatus read(SensorFrame* frame, Nanos timeout) override;
  bool write(const CommandFrame& command) override;
  const HalCounters& counters() const override { return validator_.counters(); }
  void requestStop() { stop_requested_ = true; }

 private:
  void onState(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  std::unique_ptr<lcm::LCM> lcm_;
  const RuntimeClock* clock_;
  FrameValidator validator_;
  SensorFrame newest_{};
  bool have_new_ = false;
  std::int64_t command_seq_ = 0;
  std::vector<std::uint8_t> encode_buffer_;
  volatile bool stop_requested_ = false;
};

}  // namespace stride::runtime
