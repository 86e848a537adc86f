// A second process for the udpm test: echoes goal_t from STRIDE_TEST_PING to STRIDE_TEST_PONG
// until it has echoed N messages or T seconds pass.
#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/goal_t.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: lcm_echo_peer URL COUNT TIMEOUT_S\n");
    return 2;
  }
  lcm::LCM lc(argv[1]);
  if (!lc.good()) {
    std::fprintf(stderr, "lcm_echo_peer: LCM init failed for %s\n", argv[1]);
    return 1;
  }
  const int count = std::atoi(argv[2]);
  const double timeout_s = std::atof(argv[3]);
  int echoed = 0;
  struct Handler {
    lcm::LCM* lc;
    int* echoed;
    void on(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::goal_t* g) {
      stride_lcm::goal_t reply = *g;
      reply.x = g->x * 2.0;  // proves the peer decoded the message, not just forwarded bytes
      lc->publish("STRIDE_TEST_PONG", &reply);
      ++*echoed;
    }
  } h{&lc, &echoed};
  lc.subscribe("STRIDE_TEST_PING", &Handler::on, &h);
  std::printf("ready\n");
  std::fflush(stdout);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (echoed < count && std::chrono::steady_clock::now() < end) lc.handleTimeout(50);
  return echoed == count ? 0 : 3;
}
