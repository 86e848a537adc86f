// stride_audit: real-time timing audit of a stride run, from an LCM log or live.
// Per thread (from timing_samples_t): release jitter, execution time, period, deadline misses
// (total and longest run), skipped releases, plan age; LCM sequence gaps on the HAL channels;
// p50/p99/p99.9/max, log2 histograms (JSON and PNG), pass/fail against thresholds.
#include <stride/runtime/lcm_decode.hpp>
#include <stride/runtime/timing_recorder.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>
#include <stride_lcm/timing_samples_t.hpp>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>

using nlohmann::json;
using stride::runtime::Distribution;
using stride::runtime::Log2Histogram;

namespace {

struct ThreadData {
  double period_ms = 0.0;
  std::vector<double> release, lateness, exec, plan_age;
  std::vector<bool> missed;
  int64_t skipped = 0;
  int64_t expected_next_tick = -1;
  int64_t lost_ticks = 0;  // ticks missing from the telemetry itself
  int64_t dropped_total = 0;
  int64_t batches = 0;
};

struct SeqTracker {
  int64_t last = -1;
  int64_t messages = 0, gaps = 0, missing = 0, out_of_order = 0, duplicates = 0;
  void see(int64_t seq) {
    ++messages;
    if (last >= 0) {
      if (seq == last) {
        ++duplicates;
        return;
      }
      if (seq < last) {
        ++out_of_order;
        return;
      }
      if (seq > last + 1) {
        ++gaps;
        missing += seq - last - 1;
      }
    }
    last = seq;
  }
  json toJson() const {
    return {{"messages", messages}, {"gaps", gaps}, {"missing", missing}, {"out_of_order", out_of_order}, {"duplicates", duplicates}};
  }
};

struct Audit {
  std::map<std::string, ThreadData> threads;
  SeqTracker state, command;
  int64_t undecodable = 0;

  void onEvent(const std::string& channel, const void* data, int size) {
    if (channel == stride_lcm::channels::kTimingSamples) {
      stride_lcm::timing_samples_t m;
      if (stride::runtime::decodeUntrusted(&m, data, size) < 0) {
        ++undecodable;
        return;
      }
      ThreadData& t = threads[m.thread_name];
      t.period_ms = m.period_ms;
      ++t.batches;
      t.dropped_total = std::max(t.dropped_total, m.dropped_total);
      if (t.expected_next_tick >= 0 && m.first_tick > t.expected_next_tick) t.lost_ticks += m.first_tick - t.expected_next_tick;
      t.expected_next_tick = m.first_tick + m.n;
      for (int i = 0; i < m.n; ++i) {
        const size_t k = static_cast<size_t>(i);
        t.release.push_back(m.release_ms[k]);
        t.lateness.push_back(m.lateness_ms[k]);
        t.exec.push_back(m.exec_ms[k]);
        t.missed.push_back(m.missed[k] != 0);
        t.skipped += m.skipped[k];
        t.plan_age.push_back(m.plan_age_ms[k]);
      }
    } else if (channel == stride_lcm::channels::kState) {
      stride_lcm::robot_state_t m;
      if (stride::runtime::decodeUntrusted(&m, data, size) < 0) {
        ++undecodable;
        return;
      }
      state.see(m.seq);
    } else if (channel == stride_lcm::channels::kCommand) {
      stride_lcm::joint_command_t m;
      if (stride::runtime::decodeUntrusted(&m, data, size) < 0) {
        ++undecodable;
        return;
      }
      command.see(m.seq);
    }
  }
};

json distJson(const Distribution& d) {
  return {{"count", d.count}, {"p50", d.p50}, {"p99", d.p99}, {"p999", d.p999}, {"max", d.max}, {"mean", d.mean}};
}

json histJson(const Log2Histogram& h) {
  json bins = json::array();
  for (size_t k = 0; k < h.counts.size(); ++k) bins.push_back({{"upper_ms", h.binUpperMs(k)}, {"count", h.counts[k]}});
  return bins;
}

void drawHistogram(cv::Mat& img, const cv::Rect& area, const Log2Histogram& h, const std::string& title) {
  cv::rectangle(img, area, cv::Scalar(200, 200, 200), 1);
  cv::putText(img, title, area.tl() + cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (h.counts.empty()) return;
  int64_t peak = 1;
  for (auto c : h.counts) peak = std::max<int64_t>(peak, c);
  const int n = static_cast<int>(h.counts.size());
  const int left = area.x + 50, bottom = area.y + area.height - 30, top = area.y + 30;
  const int width = (area.width - 70) / std::max(n, 1);
  const double lp = std::log10(static_cast<double>(peak) + 1.0);
  for (int k = 0; k < n; ++k) {
    const double frac = std::log10(static_cast<double>(h.counts[static_cast<size_t>(k)]) + 1.0) / lp;  // log count axis
    const int bar = static_cast<int>(frac * (bottom - top));
    cv::rectangle(img, cv::Point(left + k * width + 1, bottom - bar), cv::Point(left + (k + 1) * width - 1, bottom),
                  cv::Scalar(180, 110, 40), cv::FILLED);
    if (k % 2 == 0 || n < 12) {
      char label[32];
      const double us = std::ldexp(1.0, k);
      std::snprintf(label, sizeof(label), us >= 1000 ? "<%.0fms" : "<%.0fus", us >= 1000 ? us / 1000 : us);  // bin upper edge
      cv::putText(img, label, cv::Point(left + k * width, bottom + 16), cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
    }
  }
  cv::putText(img, "log count", cv::Point(area.x + 4, top + 10), cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(80, 80, 80), 1);
}

int usage(const std::string& msg) {
  if (!msg.empty()) std::cerr << "stride_audit: " << msg << "\n";
  std::cerr << "usage: stride_audit (--log PATH | --live --duration S [--lcm-url URL]) [--out-dir DIR]\n"
               "                    [--threshold METRIC=MAX]...\n"
               "metrics: <thread>.miss_rate <thread>.jitter_p99_ms <thread>.jitter_max_ms <thread>.exec_p999_ms\n"
               "         <thread>.longest_miss_run <thread>.plan_age_max_ms state.missing command.missing\n"
               "default: wbc.miss_rate=0.001\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::optional<std::string> log_path, out_dir;
  bool live = false;
  double duration = 0.0;
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::map<std::string, double> thresholds{{"wbc.miss_rate", 0.001}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--log") log_path = value();
      else if (a == "--live") live = true;
      else if (a == "--duration") duration = std::stod(value());
      else if (a == "--lcm-url") url = value();
      else if (a == "--out-dir") out_dir = value();
      else if (a == "--threshold") {
        const std::string kv = value();
        const auto eq = kv.find('=');
        if (eq == std::string::npos) return usage("--threshold takes METRIC=MAX, got '" + kv + "'");
        thresholds[kv.substr(0, eq)] = std::stod(kv.substr(eq + 1));
      } else if (a == "--help" || a == "-h") return usage("");
      else return usage("unknown option '" + a + "'");
    } catch (const std::exception& e) {
      return usage(std::string("bad value: ") + e.what());
    }
  }
  if (live == log_path.has_value()) return usage("give exactly one of --log PATH or --live");
  if (live && !(duration > 0.0)) return usage("--live needs --duration S > 0");

  Audit audit;
  if (log_path) {
    if (!std::filesystem::exists(*log_path)) return usage("log '" + *log_path + "' does not exist");
    lcm::LogFile log(*log_path, "r");
    if (!log.good()) return usage("cannot read LCM log '" + *log_path + "'");
    while (const lcm::LogEvent* ev = log.readNextEvent()) audit.onEvent(ev->channel, ev->data, ev->datalen);
  } else {
    lcm::LCM lc(url);
    if (!lc.good()) return usage("LCM init failed for " + url);
    struct Raw {
      Audit* a;
      void on(const lcm::ReceiveBuffer* rb, const std::string& ch) { a->onEvent(ch, rb->data, static_cast<int>(rb->data_size)); }
    } raw{&audit};
    lc.subscribe(".*", &Raw::on, &raw);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
    while (std::chrono::steady_clock::now() < end) lc.handleTimeout(50);
  }

  json report;
  report["what"] = "per-thread release jitter, execution time, period and deadline misses from timing_samples_t; "
                   "sequence gaps on the HAL channels";
  report["source"] = log_path ? *log_path : ("live " + url);
  std::map<std::string, double> metrics;
  if (out_dir) std::filesystem::create_directories(*out_dir);
  for (auto& [name, t] : audit.threads) {
    std::vector<double> periods;
    for (size_t k = 1; k < t.release.size(); ++k) periods.push_back(t.release[k] - t.release[k - 1]);
    int64_t misses = 0, run = 0, longest = 0;
    for (bool m : t.missed) {
      run = m ? run + 1 : 0;
      misses += m ? 1 : 0;
      longest = std::max(longest, run);
    }
    const double ticks = static_cast<double>(t.missed.size());
    Log2Histogram hj, he;
    for (double v : t.lateness) hj.add(v);
    for (double v : t.exec) he.add(v);
    const Distribution dj = Distribution::of(t.lateness), de = Distribution::of(t.exec), dp = Distribution::of(periods),
                       da = Distribution::of(t.plan_age);
    json j;
    j["period_nominal_ms"] = t.period_ms;
    j["ticks"] = t.missed.size();
    j["batches"] = t.batches;
    j["telemetry_lost_ticks"] = t.lost_ticks;
    j["recorder_dropped"] = t.dropped_total;
    j["release_jitter_ms"] = distJson(dj);
    j["exec_ms"] = distJson(de);
    j["period_ms"] = distJson(dp);
    j["deadline_misses"] = misses;
    j["miss_rate"] = ticks > 0 ? misses / ticks : 0.0;
    j["longest_miss_run"] = longest;
    j["skipped_releases"] = t.skipped;
    if (da.count > 0) j["plan_age_ms"] = distJson(da);
    j["histogram_release_jitter"] = histJson(hj);
    j["histogram_exec"] = histJson(he);
    report["threads"][name] = j;
    metrics[name + ".miss_rate"] = j["miss_rate"];
    metrics[name + ".jitter_p99_ms"] = dj.p99;
    metrics[name + ".jitter_max_ms"] = dj.max;
    metrics[name + ".exec_p999_ms"] = de.p999;
    metrics[name + ".longest_miss_run"] = static_cast<double>(longest);
    if (da.count > 0) metrics[name + ".plan_age_max_ms"] = da.max;
    if (out_dir) {
      cv::Mat img(300, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
      char title[200];
      std::snprintf(title, sizeof(title), "%s: release jitter (p99 %.3f ms, max %.3f ms)", name.c_str(), dj.p99, dj.max);
      drawHistogram(img, cv::Rect(5, 5, 490, 290), hj, title);
      std::snprintf(title, sizeof(title), "%s: execution (p99.9 %.3f ms, max %.3f ms)", name.c_str(), de.p999, de.max);
      drawHistogram(img, cv::Rect(505, 5, 490, 290), he, title);
      cv::imwrite((std::filesystem::path(*out_dir) / ("timing_" + name + ".png")).string(), img);
    }
  }
  report["lcm"]["state"] = audit.state.toJson();
  report["lcm"]["command"] = audit.command.toJson();
  report["lcm"]["undecodable"] = audit.undecodable;
  metrics["state.missing"] = static_cast<double>(audit.state.missing);
  metrics["command.missing"] = static_cast<double>(audit.command.missing);

  bool pass = true;
  json rules = json::array();
  for (const auto& [metric, limit] : thresholds) {
    auto it = metrics.find(metric);
    if (it == metrics.end()) {
      rules.push_back({{"metric", metric}, {"limit", limit}, {"pass", false}, {"why", "not measured in this run"}});
      pass = false;
      continue;
    }
    const bool ok = it->second <= limit;
    pass = pass && ok;
    rules.push_back({{"metric", metric}, {"value", it->second}, {"limit", limit}, {"pass", ok}});
  }
  report["rules"] = rules;
  report["pass"] = pass;
  if (audit.threads.empty()) report["warning"] = "no timing_samples_t found on " + std::string(stride_lcm::channels::kTimingSamples);
  if (out_dir) std::ofstream(std::filesystem::path(*out_dir) / "audit.json") << report.dump(2) << "\n";
  std::cout << report.dump() << std::endl;
  return pass ? 0 : 1;
}
