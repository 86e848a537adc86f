#!/usr/bin/python3
"""Plot a stride_plan solution JSON: base, feet, forces and contact schedule -> PNG."""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

LEGS = ["LF", "RF", "LH", "RH"]
COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red"]


def main(src, dst):
    d = json.load(open(src))
    S = d["samples"]
    t = [s["t"] for s in S]
    fig, ax = plt.subplots(3, 2, figsize=(13, 11))
    fig.suptitle(f'{d["name"]}: {d["status"]}, {d["iterations"]} it, {d["solve_ms"]:.0f} ms, '
                 f'inf_pr {d["final_inf_pr"]:.1e}, cost {d["final_cost"]:.3f}')
    a = ax[0, 0]
    for k, lab in enumerate("xyz"):
        a.plot(t, [s["base_position"][k] for s in S], label=f"base {lab}")
    a.plot(t, [s["base_euler"][2] for s in S], "--", label="yaw [rad]")
    a.set_title("base (CoM) position"); a.set_xlabel("t [s]"); a.legend(); a.grid(True)
    a = ax[0, 1]
    a.plot([s["base_position"][0] for s in S], [s["base_position"][1] for s in S], "k-", label="base")
    for i, leg in enumerate(LEGS):
        a.plot([s["foot_position"][i][0] for s in S], [s["foot_position"][i][1] for s in S], color=COLORS[i], label=leg)
        sch = d["schedule"][i]
        a.plot([sch["stance1"][0], sch["stance2"][0]], [sch["stance1"][1], sch["stance2"][1]], "o", color=COLORS[i])
    a.set_title("top view (o: footholds)"); a.set_aspect("equal"); a.legend(); a.grid(True)
    a = ax[1, 0]
    for i, leg in enumerate(LEGS):
        a.plot(t, [s["foot_position"][i][2] for s in S], color=COLORS[i], label=leg)
    a.set_title("foot height (sphere centre)"); a.set_xlabel("t [s]"); a.legend(); a.grid(True)
    a = ax[1, 1]
    a.plot(t, [s["base_linear_velocity"][0] for s in S], label="v_x")
    a.plot(t, [s["base_linear_velocity"][2] for s in S], label="v_z")
    a.plot(t, [s["base_angular_velocity"][1] for s in S], "--", label="w_y")
    a.set_title("base velocity"); a.set_xlabel("t [s]"); a.legend(); a.grid(True)
    a = ax[2, 0]
    for i, leg in enumerate(LEGS):
        a.plot(t, [s["foot_force"][i][2] for s in S], color=COLORS[i], label=f"{leg} f_z")
        a.plot(t, [s["foot_force"][i][0] for s in S], ":", color=COLORS[i])
    a.set_title("contact forces (solid f_z, dotted f_x) [N]"); a.set_xlabel("t [s]"); a.legend(); a.grid(True)
    a = ax[2, 1]
    for i, leg in enumerate(LEGS):
        on = None
        for s in S + [None]:
            c = s is not None and s["contact"][i]
            if c and on is None:
                on = s["t"]
            if not c and on is not None:
                end = s["t"] if s is not None else t[-1]
                a.broken_barh([(on, end - on)], (i - 0.4, 0.8), color=COLORS[i])
                on = None
    a.set_yticks(range(4)); a.set_yticklabels(LEGS); a.set_xlim(0, t[-1])
    a.set_title("contact schedule (bars: stance)"); a.set_xlabel("t [s]"); a.grid(True)
    fig.tight_layout()
    fig.savefig(dst, dpi=80)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_plan.py PLAN.json OUT.png")
    main(sys.argv[1], sys.argv[2])
