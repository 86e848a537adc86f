#include <stride/lmtr_tools/shard_pool.hpp>

#include <spawn.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace stride::lmtr_tools {
namespace fs = std::filesystem;

namespace {

// The pool's children, for the signal handler: a SIGTERM/SIGINT to the pool (a scheduler
// cancelling the job) ends the shards too. Fixed array: the handler may only touch plain data.
constexpr int kMaxChildren = 256;
volatile sig_atomic_t g_children[kMaxChildren];

extern "C" void forwardSignal(int sig) {
  for (int i = 0; i < kMaxChildren; ++i)
    if (g_children[i] > 0) kill(static_cast<pid_t>(g_children[i]), SIGTERM);
  signal(sig, SIG_DFL);
  raise(sig);
}

void rememberChild(pid_t pid, bool add) {
  for (int i = 0; i < kMaxChildren; ++i) {
    if (add && g_children[i] == 0) {
      g_children[i] = pid;
      return;
    }
    if (!add && g_children[i] == pid) {
      g_children[i] = 0;
      return;
    }
  }
}

std::int64_t parseInt(const std::string& opt, const std::string& v) {
  try {
    std::size_t used = 0;
    const long long n = std::stoll(v, &used);
    if (used != v.size()) throw std::invalid_argument(v);
    return n;
  } catch (const std::exception&) {
    throw std::invalid_argument(opt + " expects an integer, got '" + v + "'");
  }
}

std::string formatDuration(double s) {
  char buf[32];
  if (s < 0 || s > 1e7) return "?";
  if (s < 90) std::snprintf(buf, sizeof(buf), "%.0fs", s);
  else if (s < 5400) std::snprintf(buf, sizeof(buf), "%.0fm%02.0fs", std::floor(s / 60), std::fmod(s, 60));
  else std::snprintf(buf, sizeof(buf), "%.1fh", s / 3600);
  return buf;
}

int runOneShard(const std::string& tool, const ShardOptions& o, const lmtr::DatasetSpec& spec,
                const TaskFunction& task) {
  lmtr::ShardWriter writer(o.out_dir, spec, o.shard, o.num_shards);
  const auto [begin, end] = shardRange(o.num_tasks, o.shard, o.num_shards);
  if (writer.complete()) {
    std::printf("%s: shard %d of %d already complete (%lld records)\n", tool.c_str(), o.shard, o.num_shards,
                static_cast<long long>(writer.recordsWritten()));
    return 0;
  }
  if (writer.tasksDone() > 0)
    std::printf("%s: shard %d of %d resumes after %lld of %lld tasks\n", tool.c_str(), o.shard, o.num_shards,
                static_cast<long long>(writer.tasksDone()), static_cast<long long>(end - begin));
  std::vector<double> records;
  const auto rd = static_cast<std::size_t>(spec.recordDim());
  for (std::int64_t t = begin + writer.tasksDone(); t < end; ++t) {
    records.clear();
    const bool kept = task(t, &records);
    if (records.size() % rd != 0)
      throw std::logic_error("task " + std::to_string(t) + " returned a partial record");
    if (!kept) records.clear();
    writer.addTask(records.data(), static_cast<std::int64_t>(records.size() / rd), kept);
    if (!o.quiet)
      std::printf("%s: shard %d task %lld: %s, %zu records\n", tool.c_str(), o.shard, static_cast<long long>(t),
                  kept ? "kept" : "dropped", records.size() / rd);
    std::fflush(stdout);
  }
  const lmtr::ShardInfo info = writer.finish();
  std::printf("%s: shard %d of %d complete: %lld records from %lld of %lld tasks\n", tool.c_str(), o.shard,
              o.num_shards, static_cast<long long>(info.records), static_cast<long long>(info.tasks_kept),
              static_cast<long long>(info.tasks_attempted));
  return 0;
}

int runPool(const std::string& tool, const std::string& self, const std::vector<std::string>& tool_args,
            const ShardOptions& o) {
  const std::string log_dir = (fs::path(o.out_dir) / "logs").string();
  fs::create_directories(log_dir);
  std::map<pid_t, int> running;  // pid -> shard
  if (o.jobs > kMaxChildren) throw std::invalid_argument("--jobs above " + std::to_string(kMaxChildren));
  signal(SIGTERM, forwardSignal);
  signal(SIGINT, forwardSignal);
  std::vector<int> failed;
  int next = 0;
  const bool tty = isatty(fileno(stderr)) != 0;
  const auto t_start = std::chrono::steady_clock::now();
  auto last_print = t_start - std::chrono::seconds(100);
  std::int64_t done_at_start = -1;

  const auto display = [&](bool final) {
    std::int64_t done = 0, kept = 0, records = 0;
    int complete = 0;
    for (int i = 0; i < o.num_shards; ++i) {
      const lmtr::ShardProgress p = lmtr::readShardProgress(o.out_dir, i, o.num_shards);
      done += p.tasks_done;
      kept += p.tasks_kept;
      records += p.records;
      complete += p.complete ? 1 : 0;
    }
    if (done_at_start < 0) done_at_start = done;
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - t_start).count();
    if (!final && !tty && now - last_print < std::chrono::seconds(10)) return;
    last_print = now;
    const double rate = elapsed > 0 ? static_cast<double>(done - done_at_start) / elapsed : 0.0;
    const double eta = rate > 0 ? static_cast<double>(o.num_tasks - done) / rate : -1.0;
    std::fprintf(stderr, "%s%s: shards %d/%d, tasks %lld/%lld (kept %lld), records %lld, %.2f tasks/s, %s elapsed, ETA %s%s",
                 tty ? "\r" : "", tool.c_str(), complete, o.num_shards, static_cast<long long>(done),
                 static_cast<long long>(o.num_tasks), static_cast<long long>(kept), static_cast<long long>(records),
                 rate, formatDuration(elapsed).c_str(), formatDuration(eta).c_str(), tty && !final ? "   " : "\n");
    std::fflush(stderr);
  };

  while (next < o.num_shards || !running.empty()) {
    while (next < o.num_shards && static_cast<int>(running.size()) < o.jobs) {
      const int i = next++;
      if (lmtr::readShardProgress(o.out_dir, i, o.num_shards).complete) continue;
      std::vector<std::string> argv_s{self};
      argv_s.insert(argv_s.end(), tool_args.begin(), tool_args.end());
      for (const std::string& s : {std::string("--out"), o.out_dir, std::string("--tasks"), std::to_string(o.num_tasks),
                                   std::string("--shard"), std::to_string(i), std::string("--of"),
                                   std::to_string(o.num_shards)})
        argv_s.push_back(s);
      std::vector<char*> argv;
      for (auto& s : argv_s) argv.push_back(s.data());
      argv.push_back(nullptr);
      const std::string log = (fs::path(log_dir) / (lmtr::shardBaseName(i, o.num_shards) + ".log")).string();
      posix_spawn_file_actions_t actions;
      posix_spawn_file_actions_init(&actions);
      posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      posix_spawn_file_actions_adddup2(&actions, 1, 2);
      pid_t pid = 0;
      const int rc = posix_spawn(&pid, self.c_str(), &actions, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&actions);
      if (rc != 0) throw std::runtime_error("cannot start '" + self + "' for shard " + std::to_string(i));
      running[pid] = i;
      rememberChild(pid, true);
    }
    display(false);
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid > 0 && running.count(pid)) {
      const int shard = running[pid];
      running.erase(pid);
      rememberChild(pid, false);
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) failed.push_back(shard);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  display(true);
  if (!failed.empty()) {
    for (int i : failed)
      std::fprintf(stderr, "%s: shard %d failed; see %s/%s.log (re-run the same command to resume)\n", tool.c_str(), i,
                   log_dir.c_str(), lmtr::shardBaseName(i, o.num_shards).c_str());
    return 1;
  }
  lmtr::writeManifest(o.out_dir, o.num_shards);
  std::printf("%s: dataset complete: %s/manifest.json\n", tool.c_str(), o.out_dir.c_str());
  return 0;
}

}  // namespace

ShardOptions parseShardOptions(std::vector<std::string>* args) {
  ShardOptions o;
  std::vector<std::string> rest;
  for (std::size_t i = 0; i < args->size(); ++i) {
    const std::string& a = (*args)[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= args->size()) throw std::invalid_argument(a + " needs a value");
      return (*args)[++i];
    };
    if (a == "--out") o.out_dir = value();
    else if (a == "--tasks") o.num_tasks = parseInt(a, value());
    else if (a == "--shard") o.shard = static_cast<int>(parseInt(a, value()));
    else if (a == "--of") o.num_shards = static_cast<int>(parseInt(a, value()));
    else if (a == "--jobs") o.jobs = static_cast<int>(parseInt(a, value()));
    else if (a == "--finalize") o.finalize_only = true;
    else if (a == "--quiet") o.quiet = true;
    else rest.push_back(a);
  }
  if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
  if (o.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
  if (!o.finalize_only && o.num_tasks < 1) throw std::invalid_argument("--tasks N (N >= 1) is required");
  if (o.shard >= 0 && o.num_shards < 1) throw std::invalid_argument("--shard needs --of N");
  if (o.finalize_only && o.num_shards < 1) throw std::invalid_argument("--finalize needs --of N");
  if (o.num_shards == 0) o.num_shards = static_cast<int>(std::min<std::int64_t>(o.num_tasks, 8));
  if (o.num_shards < 1) throw std::invalid_argument("--of must be >= 1");
  if (!o.finalize_only && o.num_shards > o.num_tasks) throw std::invalid_argument("--of exceeds --tasks");
  if (o.shard >= o.num_shards) throw std::invalid_argument("--shard must be < --of");
  *args = rest;
  return o;
}

std::pair<std::int64_t, std::int64_t> shardRange(std::int64_t num_tasks, int index, int num_shards) {
  return {num_tasks * index / num_shards, num_tasks * (index + 1) / num_shards};
}

int runSharded(const std::string& tool_name, const std::string& self, const std::vector<std::string>& tool_args,
               const ShardOptions& options, const lmtr::DatasetSpec& spec, const TaskFunction& task) {
  try {
    if (options.finalize_only) {
      lmtr::writeManifest(options.out_dir, options.num_shards);
      std::printf("%s: wrote %s/manifest.json\n", tool_name.c_str(), options.out_dir.c_str());
      return 0;
    }
    if (options.shard >= 0) return runOneShard(tool_name, options, spec, task);
    return runPool(tool_name, self, tool_args, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", tool_name.c_str(), e.what());
    return 1;
  }
}

}  // namespace stride::lmtr_tools
