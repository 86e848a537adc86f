#!/usr/bin/python3
"""Plots of a stride run for the report folder (Debian's /usr/bin/python3 with matplotlib).

usage: plot_run.py REPORT_DIR
reads  REPORT_DIR/tracking.csv  (planned = the WBC's reference, executed = measured; runtime/mpc TrackingLog)
       REPORT_DIR/solver.csv    (cost and inf_pr per Ipopt iteration per MPC cycle)
writes REPORT_DIR/base_tracking.png   planned against executed base position and orientation
       REPORT_DIR/tracking_error.png  base position and orientation errors over time with moving averages (paper Fig. 9)
       REPORT_DIR/feet.png            planned against executed foot heights and xy paths
       REPORT_DIR/convergence.png     cost and primal infeasibility per iteration, one line per cycle (paper Fig. 6)
and prints what it wrote.
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cols = {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}
    return cols


def moving_average(v, n):
    out, acc = [], 0.0
    for i, x in enumerate(v):
        acc += x
        if i >= n:
            acc -= v[i - n]
        out.append(acc / min(i + 1, n))
    return out


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def main(d):
    written = []
    tpath = os.path.join(d, "tracking.csv")
    if os.path.exists(tpath):
        c = read_csv(tpath)
        t = c["t"]
        fig, ax = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
        for i, k in enumerate(["x", "y", "z"]):
            ax[i][0].plot(t, c["ref_" + k], "--", label="planned")
            ax[i][0].plot(t, c["meas_" + k], label="executed")
            ax[i][0].set_ylabel(k + " [m]")
        for i, k in enumerate(["roll", "pitch", "yaw"]):
            ax[i][1].plot(t, [math.degrees(v) for v in c["ref_" + k]], "--", label="planned")
            ax[i][1].plot(t, [math.degrees(v) for v in c["meas_" + k]], label="executed")
            ax[i][1].set_ylabel(k + " [deg]")
        ax[0][0].legend()
        ax[2][0].set_xlabel("t [s]")
        ax[2][1].set_xlabel("t [s]")
        fig.suptitle("base: planned (WBC reference) vs executed")
        fig.tight_layout()
        p = os.path.join(d, "base_tracking.png")
        fig.savefig(p, dpi=90)
        written.append(p)
        plt.close(fig)

        pos_err = [math.sqrt(sum((c["meas_" + k][i] - c["ref_" + k][i]) ** 2 for k in "xyz")) for i in range(len(t))]
        rot_err = [math.degrees(math.sqrt(sum(wrap(c["meas_" + k][i] - c["ref_" + k][i]) ** 2 for k in ["roll", "pitch", "yaw"])))
                   for i in range(len(t))]
        n = max(1, int(1.0 / max(1e-6, (t[-1] - t[0]) / max(1, len(t) - 1))))  # 1 s window
        fig, ax = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
        ax[0].plot(t, pos_err, lw=0.6, label="error")
        ax[0].plot(t, moving_average(pos_err, n), lw=1.5, label="SMA 1 s")
        ax[0].set_ylabel("position error [m]")
        ax[0].legend()
        ax[1].plot(t, rot_err, lw=0.6, label="error")
        ax[1].plot(t, moving_average(rot_err, n), lw=1.5, label="SMA 1 s")
        ax[1].set_ylabel("orientation error [deg]")
        ax[1].set_xlabel("t [s]")
        rmse_p = math.sqrt(sum(e * e for e in pos_err) / len(pos_err))
        rmse_r = math.sqrt(sum(e * e for e in rot_err) / len(rot_err))
        fig.suptitle("base tracking errors: RMSE %.2f mm, %.2f deg (paper Fig. 9: 6.55 mm, 1.07 deg on hardware)"
                     % (1000 * rmse_p, rmse_r))
        fig.tight_layout()
        p = os.path.join(d, "tracking_error.png")
        fig.savefig(p, dpi=90)
        written.append(p)
        plt.close(fig)

        fig, ax = plt.subplots(1, 2, figsize=(12, 5))
        for leg, col in zip(["LF", "RF", "LH", "RH"], ["C0", "C1", "C2", "C3"]):
            ax[0].plot(t, c["ref_%s_z" % leg], "--", color=col)
            ax[0].plot(t, c["meas_%s_z" % leg], color=col, label=leg)
            ax[1].plot(c["ref_%s_x" % leg], c["ref_%s_y" % leg], "--", color=col)
            ax[1].plot(c["meas_%s_x" % leg], c["meas_%s_y" % leg], color=col, label=leg)
        ax[0].set_xlabel("t [s]")
        ax[0].set_ylabel("foot z [m] (dashed: planned)")
        ax[0].legend()
        ax[1].set_xlabel("x [m]")
        ax[1].set_ylabel("y [m]")
        ax[1].set_aspect("equal", adjustable="datalim")
        fig.suptitle("feet: planned (dashed) vs executed")
        fig.tight_layout()
        p = os.path.join(d, "feet.png")
        fig.savefig(p, dpi=90)
        written.append(p)
        plt.close(fig)

    spath = os.path.join(d, "solver.csv")
    if os.path.exists(spath):
        s = read_csv(spath)
        if s:
            cycles = sorted(set(int(v) for v in s["cycle"]))
            fig, ax = plt.subplots(1, 2, figsize=(12, 5))
            cmap = plt.get_cmap("viridis")
            for j, cy in enumerate(cycles):
                it = [s["iteration"][i] for i in range(len(s["cycle"])) if int(s["cycle"][i]) == cy]
                co = [s["cost"][i] for i in range(len(s["cycle"])) if int(s["cycle"][i]) == cy]
                pr = [max(1e-12, s["inf_pr"][i]) for i in range(len(s["cycle"])) if int(s["cycle"][i]) == cy]
                colour = cmap(j / max(1, len(cycles) - 1))
                ax[0].plot(it, co, color=colour, lw=0.7)
                ax[1].semilogy(it, pr, color=colour, lw=0.7)
            ax[0].set_xlabel("iteration")
            ax[0].set_ylabel("cost")
            ax[1].set_xlabel("iteration")
            ax[1].set_ylabel("primal infeasibility (Ipopt inf_pr)")
            ax[1].axhline(1e-2, ls=":", color="k", label="acceptable")
            ax[1].axhline(1e-4, ls="-", color="k", label="preferred")
            ax[1].legend()
            fig.suptitle("refinement per MPC cycle (%d cycles, dark to light = later cycles; paper Fig. 6)" % len(cycles))
            fig.tight_layout()
            p = os.path.join(d, "convergence.png")
            fig.savefig(p, dpi=90)
            written.append(p)
            plt.close(fig)
    for p in written:
        print("wrote", p)
    return 0 if written else 1


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
