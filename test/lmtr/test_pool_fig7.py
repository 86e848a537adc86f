#!/usr/bin/python3
"""pool_fig7.py pools blocks of lmtr_fig7 runs: a never-acceptable run counts as max_iterations + 1,
the pooled ratio is of summed counts over all blocks, and bad input is refused with a reason."""
import json
import os
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
script = os.path.join(here, "..", "..", "tools", "lmtr", "pool_fig7.py")


def block(lmtr, heur, first_task, max_iterations=60, cycles=2):
    return {"cases": [{"name": "lmtr_decoder"},
                      {"name": "lmtr_fig7", "max_iterations": max_iterations, "cycles_per_task": cycles,
                       "first_task": first_task, "seed": 1000, "model": {"file": "m.lmtr"},
                       "lmtr": {"iterations_to_acceptable_violation": {"iterations": lmtr}},
                       "heuristic": {"iterations_to_acceptable_violation": {"iterations": heur}}}]}


def run(docs):
    with tempfile.TemporaryDirectory() as d:
        paths = []
        for i, doc in enumerate(docs):
            p = os.path.join(d, f"b{i}.json")
            with open(p, "w") as f:
                f.write(doc if isinstance(doc, str) else json.dumps(doc))
            paths.append(p)
        return subprocess.run([sys.executable, script, "--resamples", "200", *paths], capture_output=True, text=True)


failures = []
# Block A: LMTR 2, 4 | -1, 3 (never -> 61); heuristic 6, 8 | 10, 12.  Block B: 1, 1 vs 5, 5.
r = run([block([2, 4, -1, 3], [6, 8, 10, 12], 0), block([1, 1], [5, 5], 2)])
if r.returncode != 0:
    failures.append(f"valid blocks: rc {r.returncode}, stderr {r.stderr!r}")
else:
    out = json.loads(r.stdout)
    pooled = out["pooled"]
    want = (2 + 4 + 61 + 3 + 1 + 1) / (6 + 8 + 10 + 12 + 5 + 5)
    if abs(pooled["ratio_of_censored_means"] - want) > 1e-12:
        failures.append(f"pooled ratio {pooled['ratio_of_censored_means']}, expected {want}")
    if (pooled["tasks"], pooled["cycles"], pooled["lmtr_never"], pooled["heuristic_never"]) != (3, 6, 1, 0):
        failures.append(f"pooled counts {pooled}")
    if abs(out["blocks"][0]["lmtr_censored_mean"] - 70 / 4) > 1e-12 or out["blocks"][1]["first_task"] != 2:
        failures.append(f"block summaries {out['blocks']}")
    b = out["blocks"][1]
    if (b["lmtr_never"], b["heuristic_never"]) != (0, 0):
        failures.append(f"block B has no censored run, got never counts {b['lmtr_never']} / {b['heuristic_never']}")
    # Reached by iteration k: LMTR 1, 1, 2, 3, 4, 61 -> by 0: 0, by 2: 3/6, by 4: 5/6, by 60: 5/6.
    by = pooled["lmtr_reached_by_iteration"]
    if len(by) != 61 or (by[0], by[2], by[4], by[60]) != (0.0, 3 / 6, 5 / 6, 5 / 6):
        failures.append(f"LMTR reached-by fractions {by[:6]} ... {by[-1]} (length {len(by)})")
    if pooled["heuristic_reached_by_iteration"][12] != 1.0:
        failures.append(f"heuristic reached by 12: {pooled['heuristic_reached_by_iteration'][12]}, expected 1")
    lo, hi = pooled["ratio_interval_95"]
    if not (lo <= want <= hi):
        failures.append(f"interval {lo}-{hi} leaves out the ratio {want}")
# Refused: different iteration caps, partial tasks, no lmtr_fig7 case, malformed JSON.
for name, docs, needle in [
        ("caps", [block([1, 1], [2, 2], 0), block([1, 1], [2, 2], 1, max_iterations=30)], "--max-iter"),
        ("partial task", [block([1, 1, 1], [2, 2, 2], 0)], "whole tasks"),
        ("no case", [{"cases": [{"name": "lmtr_decoder"}]}], "no lmtr_fig7 case"),
        ("malformed", ["{not json"], "pool_fig7:")]:
    r = run(docs)
    if r.returncode != 2 or needle not in r.stderr:
        failures.append(f"{name}: expected rc 2 and {needle!r} on stderr, got rc {r.returncode}, {r.stderr!r}")

if failures:
    print("\n".join(failures))
    sys.exit(1)
print("pool_fig7: pooled ratio, never counts, interval and refusals as expected")
