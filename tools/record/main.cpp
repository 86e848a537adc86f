// stride_record: records LCM traffic to an LCM log file (the format lcm-logger writes and
// lcm-logplayer, lcm-spy and lcm::LogFile read), without dropping what it received.
//
// Why not lcm-logger: it keeps LCM's default subscription queue of 30 messages, so a stall of its
// handler thread (a disk flush, a loaded machine) drops the burst that arrives meanwhile. In CI it
// recorded 893 of a 1001-tick lockstep run's states; beside three busy loops, at SCHED_FIFO 1, it
// lost one burst of 30 (14 states and 16 commands) in 1 of 4 runs. Here the queue is unbounded and the handler only appends to a buffered file.
//
// Stops on SIGINT or SIGTERM, after draining what is still queued, and prints one JSON object
// (last stdout line): the events and bytes recorded, per channel.
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <sched.h>
#include <signal.h>
#include <sys/resource.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <optional>
#include <string>

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop.store(true); }

struct Args {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel = ".*";
  std::string out;
  bool force = false;
  int rt_priority = 0;      // > 0: SCHED_FIFO at this priority, else nice -10, if permitted
  double drain_idle_s = 0.2;  // after the signal: stop once nothing came for this long
  double drain_max_s = 10.0;
};

[[noreturn]] void usage(const std::string& error) {
  std::cerr << "stride_record: " << error << "\n"
            << "usage: stride_record --out PATH [--lcm-url URL] [--channel REGEX] [--force]\n"
               "                     [--rt-priority N] [--drain-idle-s S] [--drain-max-s S]\n"
               "  --out PATH          LCM log file to write\n"
               "  --lcm-url URL       default udpm://239.255.76.67:7667?ttl=0\n"
               "  --channel REGEX     channels to record (default .*)\n"
               "  --force             overwrite PATH if it exists\n"
               "  --rt-priority N     run at SCHED_FIFO N (1-99) if permitted, else at nice -10\n"
               "  --drain-idle-s S    on SIGINT/SIGTERM, stop once no message came for S (default 0.2)\n"
               "  --drain-max-s S     ... or after S at most (default 10)\n";
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string opt = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage("option '" + opt + "' needs a value");
      return argv[++i];
    };
    auto number = [&](double lo, double hi) {
      const std::string v = value();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
        usage("option '" + opt + "' takes a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
      return x;
    };
    if (opt == "--out") a.out = value();
    else if (opt == "--lcm-url") a.lcm_url = value();
    else if (opt == "--channel") a.channel = value();
    else if (opt == "--force") a.force = true;
    else if (opt == "--rt-priority") a.rt_priority = static_cast<int>(number(1, 99));
    else if (opt == "--drain-idle-s") a.drain_idle_s = number(0.0, 60.0);
    else if (opt == "--drain-max-s") a.drain_max_s = number(0.0, 3600.0);
    else if (opt == "-h" || opt == "--help") usage("help");
    else usage("unknown option '" + opt + "'");
  }
  if (a.out.empty()) usage("--out PATH is required");
  return a;
}

struct Recorder {
  lcm::LogFile* log = nullptr;
  std::map<std::string, std::int64_t> events, bytes;
  std::int64_t total = 0;
  bool write_failed = false;

  void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    lcm::LogEvent e{};
    e.eventnum = total;
    e.timestamp = rbuf->recv_utime;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(rbuf->data_size);
    e.data = rbuf->data;
    if (log->writeEvent(&e) != 0) write_failed = true;
    ++total;
    ++events[channel];
    bytes[channel] += rbuf->data_size;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);

  // Priority first: LCM's receive thread, started below, inherits it.
  std::string scheduling = "default";
  if (args.rt_priority > 0) {
    sched_param sp{};
    sp.sched_priority = args.rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) scheduling = "fifo " + std::to_string(args.rt_priority);
    else if (setpriority(PRIO_PROCESS, 0, -10) == 0) scheduling = "nice -10";
    else
      std::cerr << "stride_record: keeps the default priority (" << std::strerror(errno)
                << "); on a loaded machine LCM's socket buffer may overflow\n";
  }

  if (!args.force) {
    if (std::FILE* f = std::fopen(args.out.c_str(), "r")) {
      std::fclose(f);
      std::cerr << "stride_record: " << args.out << " exists (use --force to overwrite)\n";
      return 6;
    }
  }
  lcm::LogFile log(args.out, "w");
  if (!log.good()) {
    std::cerr << "stride_record: cannot write " << args.out << ": " << std::strerror(errno) << "\n";
    return 6;
  }
  lcm::LCM lcm(args.lcm_url);
  if (!lcm.good()) {
    std::cerr << "stride_record: LCM could not start on " << args.lcm_url << "\n";
    return 6;
  }
  Recorder rec;
  rec.log = &log;
  lcm::Subscription* sub = lcm.subscribe(args.channel, &Recorder::onMessage, &rec);
  sub->setQueueCapacity(0);  // unbounded: nothing received is dropped

  struct sigaction sa{};
  sa.sa_handler = onSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  using Clock = std::chrono::steady_clock;
  auto last_flush = Clock::now();
  auto last_message = Clock::now();
  std::optional<Clock::time_point> stop_at;
  for (;;) {
    const int r = lcm.handleTimeout(10);
    const auto now = Clock::now();
    if (r > 0) last_message = now;
    if (r < 0 && errno != EINTR) {  // the stop signal interrupts the wait: not an error
      std::cerr << "stride_record: LCM receive failed: " << std::strerror(errno) << "\n";
      break;
    }
    // Flushed at least every 10 ms, so a reader (or the caller's readiness probe) sees the file grow.
    if (r == 0 || now - last_flush > std::chrono::milliseconds(10)) {
      std::fflush(log.getFilePtr());
      last_flush = now;
    }
    if (g_stop.load() && !stop_at) stop_at = now;
    if (stop_at && (std::chrono::duration<double>(now - last_message).count() >= args.drain_idle_s ||
                    std::chrono::duration<double>(now - *stop_at).count() >= args.drain_max_s))
      break;
  }
  std::fflush(log.getFilePtr());

  nlohmann::json by_channel = nlohmann::json::object();
  std::int64_t total_bytes = 0;
  for (const auto& [ch, n] : rec.events) {
    by_channel[ch] = {{"events", n}, {"bytes", rec.bytes[ch]}};
    total_bytes += rec.bytes[ch];
  }
  nlohmann::json j{{"log", args.out},          {"lcm_url", args.lcm_url},  {"channel_regex", args.channel},
                   {"events", rec.total},      {"data_bytes", total_bytes}, {"by_channel", by_channel},
                   {"scheduling", scheduling}, {"write_failed", rec.write_failed}};
  std::cout << j.dump() << std::endl;
  return rec.write_failed ? 6 : 0;
}
