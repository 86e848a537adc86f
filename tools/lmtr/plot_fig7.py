#!/usr/bin/python3
"""Plots stride_bench lmtr's Fig. 7 case: mean cost and primal infeasibility per iteration."""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src, out = sys.argv[1], sys.argv[2]
    with open(src) as f:
        data = json.load(f)
    fig7 = next(c for c in data["cases"] if c["name"] == "lmtr_fig7")
    fig, (ax_c, ax_p, ax_m) = plt.subplots(1, 3, figsize=(15, 4))
    for key, label, style in (("lmtr", "LMTR", "-"), ("heuristic", "Heuristic (LMTR timing + footholds)", "--"),
                              ("heuristic_plain", "Heuristic (LMTR timing)", ":")):
        c = fig7[key]
        its = range(len(c["mean_cost"]))
        ax_c.plot(its, c["mean_cost"], style, label=label)
        # The unscaled violation (Ipopt's printed inf_pr) where the JSON has it; older files have
        # only the callback's scaled inf_pr.
        v = c.get("iterations_to_acceptable_violation", {})
        unscaled = "mean_curve" in v
        ax_p.semilogy(its, v["mean_curve"] if unscaled else c["mean_inf_pr"], style, label=label)
        if unscaled:
            ax_m.semilogy(its, v["median_curve"], style, label=label)
        elif "median_inf_pr" in c:
            ax_m.semilogy(its, c["median_inf_pr"], style, label=label)
    for ax in (ax_p, ax_m):
        ax.axhline(fig7["acceptable_inf_pr"], color="gray", linestyle=":", linewidth=1, label="acceptable")
        ax.set_xlabel("iteration")
    which = "unscaled" if "mean_curve" in fig7["lmtr"].get("iterations_to_acceptable_violation", {}) else "Ipopt-scaled"
    ax_m.set_ylabel(f"median primal infeasibility ({which})")
    ax_c.set_xlabel("iteration")
    ax_c.set_ylabel("mean cost")
    ax_p.set_ylabel(f"mean primal infeasibility ({which})")
    ax_c.set_title(f"{fig7['kind']}: {fig7['runs']} RH cycles of {fig7['tasks']} held-out tasks")
    ax_p.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
