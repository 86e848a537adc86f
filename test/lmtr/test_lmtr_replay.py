#!/usr/bin/python3
"""stride_lmtr_replay runs the MPC loop without physics on the runtime's flat model (v2) by default,
applies --param overrides to the planner and says so in its JSON, and refuses bad overrides."""
import json
import subprocess
import sys

replay = sys.argv[1]
failures = []
r = subprocess.run([replay, "--cycles", "3", "--quiet", "--param", "leg_reach=0.85"], capture_output=True, text=True,
                   timeout=300)
if r.returncode != 0:
    failures.append(f"replay: rc {r.returncode}, stderr {r.stderr[-400:]!r}")
else:
    out = json.loads(r.stdout.strip().splitlines()[-1])
    if not out["model"].endswith("/lmtr_flat_v2.lmtr"):
        failures.append(f"default model {out['model']!r}, expected models/lmtr_flat_v2.lmtr (the runtime's)")
    if out["planner_params"] != {"leg_reach": 0.85}:
        failures.append(f"planner_params {out['planner_params']}, expected {{'leg_reach': 0.85}}")
    if len(out["cycles"]) != 3 or out["accepted"] < 2:
        failures.append(f"{len(out['cycles'])} cycles, {out['accepted']} accepted; expected 3 cycles, >= 2 accepted")
    if not out["x_end"] > 0.0:
        failures.append(f"the replayed plan did not move forward: x_end {out['x_end']}")
for args, needle in [(["--param", "leg_reach"], "NAME=VALUE"), (["--param", "bogus=1"], "bogus"),
                     (["--param", "leg_reach=0.8x"], "not a number"), (["--param", "leg_reach=nan"], "leg_reach")]:
    r = subprocess.run([replay, "--cycles", "1", "--quiet", *args], capture_output=True, text=True, timeout=300)
    if r.returncode == 0 or needle not in r.stderr:
        failures.append(f"{args}: expected a failure naming {needle!r}, got rc {r.returncode}, {r.stderr[-300:]!r}")
if failures:
    print("\n".join(failures))
    sys.exit(1)
print("stride_lmtr_replay: v2 by default, overrides applied and reported, bad overrides refused")
