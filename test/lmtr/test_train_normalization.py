#!/usr/bin/python3
"""train_cvae.normalization: entries that vary only by round-off are scaled by the floor, not
blown up to unit variance; real variation keeps its std; --std-floor 0 keeps the old rule."""
import os
import subprocess
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "tools", "lmtr"))
import train_cvae  # noqa: E402

rng = np.random.default_rng(0)
n = 500
a = np.stack([
    rng.normal(0.0, 1e-8, n),          # a segment's start x in its own frame: round-off only
    0.03 + rng.normal(0.0, 1e-9, n),   # a stance foot's height on flat ground
    rng.normal(0.4, 0.1, n),           # a real feature
    np.full(n, 0.2),                   # exactly constant
], axis=1)

mean, std = train_cvae.normalization(a, 1e-3)
scaled = (a - mean) / std
failures = []
if not np.all(np.abs(scaled[:, :2]) < 1e-4):
    failures.append(f"round-off entries normalized to up to {np.abs(scaled[:, :2]).max():.3g}, expected < 1e-4")
if abs(std[2] - a[:, 2].std()) > 1e-15:
    failures.append(f"real feature's std {std[2]} changed, expected {a[:, 2].std()}")
if not np.all(np.abs(scaled[:, 3]) < 1e-9):
    failures.append("constant entry not normalized to 0")

mean0, std0 = train_cvae.normalization(a, 0.0)
if not abs(((a[:, 0] - mean0[0]) / std0[0]).std() - 1.0) < 1e-12:
    failures.append("--std-floor 0: the round-off entry should keep its own (tiny) std")
if std0[3] != 1.0:
    failures.append(f"--std-floor 0: a constant entry's std is {std0[3]}, expected 1")

# A negative floor is refused by name before any data is read.
r = subprocess.run([sys.executable, os.path.join(here, "..", "..", "tools", "lmtr", "train_cvae.py"),
                    "--dataset", "/nonexistent", "--out", "/nonexistent/m.lmtr", "--std-floor", "-1"],
                   capture_output=True, text=True)
if r.returncode == 0 or "--std-floor" not in r.stderr + r.stdout:
    failures.append(f"--std-floor -1: expected an error naming the option, got rc {r.returncode}: {r.stderr.strip()}")

for f in failures:
    print("FAIL:", f)
print("ok" if not failures else f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
