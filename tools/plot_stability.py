#!/usr/bin/python3
"""Draws the stability charts of docs/stability.md from the CSV files of bench/stability_map.

usage: /usr/bin/python3 tools/plot_stability.py IN_DIR OUT_DIR
writes OUT_DIR/drag_stability.png, dsmc_stability.png, gas_stability.png
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def finite_or(x, cap):
    v = float(x)
    return v if math.isfinite(v) and v < cap else cap


def drag_chart(rows, out):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    cap = 1e3
    for ax, law, title, boundary in (
        (axes[0], "linear", "linear drag (analytic solution)", 2.0),
        (axes[1], "difelice", "Di Felice drag, Table 1 particle settling", 1.1351),
    ):
        for scheme, color in (("euler", "tab:red"), ("exponential", "tab:blue")):
            rs = [r for r in rows if r["law"] == law and r["scheme"] == scheme]
            h = [float(r["dt_over_tau"]) for r in rs]
            err = [max(finite_or(r["max_error"], cap), 1e-17) for r in rs]
            ax.loglog(h, err, "o-", color=color, ms=3, label=scheme.replace("euler", "explicit Euler"))
            bad = [(x, e) for x, e, r in zip(h, err, rs) if r["status"] == "diverged"]
            if bad:
                ax.loglog(*zip(*bad), "x", color="k", ms=7, label="diverged" if scheme == "euler" else None)
        ax.axvline(boundary, color="gray", ls="--")
        ax.text(boundary * 1.08, 1e-12, f"|1 - dt f'/m| = 1\n dt = {boundary:g} tau", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("dt / tau_p")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(f"max velocity error / initial slip (capped at {cap:g})")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "drag_stability.png"), dpi=90)
    plt.close(fig)


def dsmc_chart(rows, out):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {("nanbu", "1"): ("tab:blue", "o-"), ("nanbu", "0"): ("tab:red", "o--"),
              ("ntc", "1"): ("tab:green", "s-"), ("ntc", "0"): ("tab:orange", "s--")}
    for (scheme, sub), (color, st) in styles.items():
        rs = [r for r in rows if r["scheme"] == scheme and r["subcycling"] == sub]
        if not rs:
            continue
        eps = [float(r["eps_s"]) for r in rs]
        label = f"{scheme.upper() if scheme == 'ntc' else 'Nanbu'}, sub-cycling {'on' if sub == '1' else 'off'}"
        axes[0].semilogx(eps, [float(r["measured_over_kinetic"]) for r in rs], st, color=color, ms=4, label=label)
        axes[1].semilogx(eps, [float(r["theta_over_haff"]) for r in rs], st, color=color, ms=4, label=label)
    rs = [r for r in rows if r["scheme"] == "nanbu" and r["subcycling"] == "0"]
    if rs:
        axes[0].semilogx([float(r["eps_s"]) for r in rs], [float(r["single_step_over_kinetic"]) for r in rs],
                         "k:", label="Nanbu single step: erf(sqrt(pi) / 2a)")
    ax2 = axes[0].twiny()
    ax2.set_xscale("log")
    ax2.set_xlim(axes[0].get_xlim())
    ticks = [r for r in rows if r["scheme"] == "nanbu" and r["subcycling"] == "1"]
    ax2.set_xticks([float(r["eps_s"]) for r in ticks][::2])
    ax2.set_xticklabels([f"{float(r['nu_dt']):.2g}" for r in ticks][::2], fontsize=7)
    ax2.set_xlabel("nu0 dt (collisions per parcel per step)", fontsize=8)
    axes[0].set_xlabel("eps_s (fixed dt = 1e-5 s)")
    axes[0].set_ylabel("collisions measured / kinetic theory")
    axes[0].set_ylim(0, 1.2)
    axes[0].legend(fontsize=7, loc="lower left")
    axes[1].set_xlabel("eps_s (fixed dt = 1e-5 s)")
    axes[1].set_ylabel("theta / theta_Haff at t = max(tau_Haff, 10 dt)")
    axes[1].set_yscale("log")
    axes[1].axhline(1.0, color="gray", ls="--")
    axes[1].set_title("homogeneous cooling, e = 0.9", fontsize=10)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "dsmc_stability.png"), dpi=90)
    plt.close(fig)


def gas_chart(rows, out):
    fig, ax = plt.subplots(figsize=(7, 4.2))
    off = [r for r in rows if r["step_check"] == "0"]
    on = [r for r in rows if r["step_check"] == "1"]
    c = [float(r["cfl"]) for r in off]
    ax.semilogy(c, [max(float(r["max_speed_over_ug"]), 1e-3) for r in off], "o-", color="tab:red",
                label="step check off: max |u| / U_g over the run")
    bad = [(float(r["cfl"]), float(r["max_speed_over_ug"])) for r in off if r["status"] == "diverged"]
    if bad:
        ax.semilogy(*zip(*bad), "x", color="k", ms=8, label="diverged (velocity bound 100 U_g)")
    ok = [(float(r["cfl"]), float(r["max_speed_over_ug"])) for r in on if r["status"] == "bounded"]
    ref = [(float(r["cfl"]), float(r["max_speed_over_ug"])) for r in on if r["status"] == "refused"]
    if ok:
        ax.semilogy(*zip(*ok), "s", mfc="none", color="tab:blue", label="step check on: ran 400 steps")
    if ref:
        ax.semilogy([x for x, _ in ref], [0.5] * len(ref), "v", color="tab:blue",
                    label="step check on: stopped with the CFL message")
    val = [float(r["cfl"]) for r in on if r["validator"] != "accepted"]
    if val:
        ax.axvspan(min(val), max(c), color="gray", alpha=0.12, label="refused by riser validate")
    ax.axvline(1.0, color="gray", ls="--")
    ax.set_xlabel("Courant number of the Poiseuille peak, 1.5 U_g dt / dy")
    ax.set_ylabel("max |u| / U_g")
    ax.set_title("gas channel, U_g = 1 m/s, fixed dt, 400 steps", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "gas_stability.png"), dpi=90)
    plt.close(fig)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    src, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    drag_chart(read(os.path.join(src, "drag.csv")), out)
    dsmc_chart(read(os.path.join(src, "dsmc.csv")), out)
    gas_chart(read(os.path.join(src, "gas.csv")), out)
    print(f"wrote {out}/drag_stability.png, dsmc_stability.png, gas_stability.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
