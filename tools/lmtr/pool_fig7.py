#!/usr/bin/env python3
"""Pools the lmtr_fig7 cases of several `stride_bench lmtr` JSONs (blocks of held-out tasks).

Per block and over all: censored mean iterations to the acceptable unscaled violation (a run that
never gets there counts as max_iterations + 1), LMTR / heuristic, medians, runs that never get
there, and a 95 % interval of the pooled ratio from resampling whole tasks (all cycles of a drawn
task), as the bench's own ratio_interval_95 does for one block. Also, per iteration k, the fraction
of runs that have reached the threshold by k (the mean hides that LMTR's count is mostly a few
long runs). Prints JSON; --png also plots those fractions and the blocks' ratios.

  tools/lmtr/pool_fig7.py models/lmtr_flat_v2.fig7.json models/lmtr_flat_v2.fig7_tasks240.json ...
"""
import argparse
import json
import random
import statistics
import sys


def load_block(path):
    with open(path) as f:
        doc = json.load(f)
    cases = [c for c in doc.get("cases", []) if c.get("name") == "lmtr_fig7"]
    if not cases:
        raise ValueError(f"{path}: no lmtr_fig7 case")
    c = cases[0]
    never = c["max_iterations"] + 1
    cycles = c["cycles_per_task"]
    runs = {}
    for guess in ("lmtr", "heuristic"):
        its = c[guess]["iterations_to_acceptable_violation"]["iterations"]
        runs[guess] = [never if v < 0 else v for v in its]
    if len(runs["lmtr"]) != len(runs["heuristic"]) or len(runs["lmtr"]) % cycles:
        raise ValueError(f"{path}: {len(runs['lmtr'])} LMTR and {len(runs['heuristic'])} heuristic runs, "
                         f"not whole tasks of {cycles} cycles")
    tasks = [(runs["lmtr"][i:i + cycles], runs["heuristic"][i:i + cycles]) for i in range(0, len(runs["lmtr"]), cycles)]
    return {"file": path, "first_task": c.get("first_task", 0), "seed": c.get("seed"),
            "model": c.get("model", {}).get("file"), "never_counts_as": never, "tasks": tasks}


def reached_by(runs, never):
    """Fraction of the runs at or below the threshold by iteration k, for k = 0 .. never - 1."""
    return [sum(1 for v in runs if v <= k) / len(runs) for k in range(never)]


def summarize(tasks, resamples, rng, never):
    lmtr = [x for a, _ in tasks for x in a]
    heur = [x for _, b in tasks for x in b]

    def ratio(ts):
        return sum(sum(a) for a, _ in ts) / sum(sum(b) for _, b in ts)

    draws = sorted(ratio([rng.choice(tasks) for _ in tasks]) for _ in range(resamples))
    return {"tasks": len(tasks), "cycles": len(lmtr),
            "lmtr_censored_mean": sum(lmtr) / len(lmtr), "heuristic_censored_mean": sum(heur) / len(heur),
            "ratio_of_censored_means": ratio(tasks),
            "ratio_interval_95": [draws[int(0.025 * resamples)], draws[int(0.975 * resamples) - 1]],
            "lmtr_median": statistics.median(lmtr), "heuristic_median": statistics.median(heur),
            "lmtr_never": lmtr.count(never), "heuristic_never": heur.count(never),
            "lmtr_reached_by_iteration": reached_by(lmtr, never),
            "heuristic_reached_by_iteration": reached_by(heur, never)}


def plot(out, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pooled = out["pooled"]
    fig, (ax_r, ax_b) = plt.subplots(1, 2, figsize=(12, 4.2))
    for key, label, style in (("lmtr", "LMTR", "-"), ("heuristic", "Heuristic (LMTR timing + footholds)", "--")):
        frac = pooled[f"{key}_reached_by_iteration"]
        ax_r.step(range(len(frac)), [100 * f for f in frac], style, where="post",
                  label=f"{label}: censored mean {pooled[f'{key}_censored_mean']:.2f}, median {pooled[f'{key}_median']:g}")
    ax_r.set_xlabel("refinement iteration k")
    ax_r.set_ylabel("runs at the acceptable violation by k (%)")
    ax_r.set_ylim(0, 100)
    ax_r.grid(alpha=0.3)
    ax_r.legend(fontsize=8, loc="lower right")
    ax_r.set_title(f"{pooled['cycles']} receding-horizon cycles of {pooled['tasks']} held-out tasks")
    names = [f"{b['first_task']}-{b['first_task'] + b['tasks'] - 1}" for b in out["blocks"]] + ["pooled"]
    rows = out["blocks"] + [pooled]
    for i, r in enumerate(rows):
        lo, hi = r["ratio_interval_95"]
        ratio = r["ratio_of_censored_means"]
        ax_b.errorbar([i], [ratio], yerr=[[ratio - lo], [hi - ratio]], fmt="o", capsize=4,
                      color="black" if i == len(rows) - 1 else "tab:blue")
    ax_b.axhline(0.5, color="gray", linestyle=":", label="half")
    ax_b.set_xticks(range(len(rows)))
    ax_b.set_xticklabels(names, rotation=30, fontsize=8)
    ax_b.set_xlabel("tasks")
    ax_b.set_ylabel("LMTR / heuristic, censored mean iterations")
    ax_b.legend(fontsize=8)
    ax_b.set_title("ratio with 95 % interval over resampled tasks")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", nargs="+", help="stride_bench lmtr JSON files (one block of tasks each)")
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0, help="resampling seed")
    ap.add_argument("--png", help="also plot the reached-by-iteration fractions and the blocks' ratios")
    a = ap.parse_args(argv)
    if a.resamples < 10:
        ap.error("--resamples must be >= 10")
    try:
        blocks = [load_block(p) for p in a.json]
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        print(f"pool_fig7: {e}", file=sys.stderr)
        return 2
    if len({b["never_counts_as"] for b in blocks}) != 1:
        print("pool_fig7: the blocks were run with different --max-iter", file=sys.stderr)
        return 2
    rng = random.Random(a.seed)
    never = blocks[0]["never_counts_as"]
    out = {"measured": "Fig. 7 pooled over blocks of held-out tasks: censored mean iterations to the acceptable "
                       "unscaled violation, LMTR / heuristic; interval: 2.5 and 97.5 percentiles over resampled tasks; "
                       "*_reached_by_iteration[k]: fraction of the runs at or below the threshold by iteration k",
           "blocks": [], "resamples": a.resamples}
    for b in blocks:
        s = summarize(b["tasks"], a.resamples, rng, never)
        s.update({"file": b["file"], "first_task": b["first_task"], "seed": b["seed"], "model": b["model"]})
        out["blocks"].append(s)
    out["pooled"] = summarize([t for b in blocks for t in b["tasks"]], a.resamples, rng, never)
    if a.png:
        plot(out, a.png)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
