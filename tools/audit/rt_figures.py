"""Prints the figures of a realtime_trot.sh run directory (stride_audit's audit.json, the summaries)."""
import json
import sys

out = sys.argv[1]
a = json.load(open(out + "/audit/audit.json"))
o = json.load(open(out + "/onboard.json"))
s = json.load(open(out + "/sim.json"))
for name, t in sorted(a.get("threads", {}).items()):
    j, e = t["release_jitter_ms"], t["exec_ms"]
    print(f"{name}: ticks {t['ticks']}, release jitter p50 {j['p50']:.4f} p99 {j['p99']:.4f} max {j['max']:.4f} ms, "
          f"exec p50 {e['p50']:.4f} p99 {e['p99']:.4f} p99.9 {e['p999']:.4f} max {e['max']:.4f} ms, "
          f"misses {t['deadline_misses']} ({100 * t['miss_rate']:.3f}%), longest run {t['longest_miss_run']}, "
          f"skipped {t['skipped_releases']}")
print("onboard: rt_priority", o.get("rt_priority"), "memory_locked", o.get("memory_locked"),
      "wbc_cpu_exclusive", o.get("realtime_setup", {}).get("wbc_cpu_exclusive"),
      "stale_ticks", o.get("stale_ticks"), "watchdog_trips", o.get("watchdog_trips"),
      "replans", o.get("replans"), "fallbacks", o.get("fallbacks"))
print("sim: ticks", s.get("ticks"), "overruns", s.get("overruns"), "fell", s.get("fell"),
      "distance_m", round(s.get("distance_m", 0.0), 3), "watchdog_trips", s.get("watchdog_trips"))
print("lcm:", json.dumps(a.get("lcm")), "audit pass:", a.get("pass"))
