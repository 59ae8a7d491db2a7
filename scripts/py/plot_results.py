#!/usr/bin/python3
"""Plots of hetuav-sim outputs (Debian's matplotlib, PNG).

    plot_results.py run DIR [--out OUT]        trajectories, per-slot secrecy/energy, bars
    plot_results.py sweep DIR... [--out OUT]   secrecy and energy against N_K (one DIR per scenario)
    plot_results.py training DIR... [--out OUT]  episode reward vs episode from hetuav-train's
                                                 adapt.csv files (mean and spread over the DIRs
                                                 sharing a name, e.g. seed1/guided seed2/guided)
"""
import csv
import argparse
import glob
import json
import math
import os
import statistics

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
          "#7f7f7f", "#d62728"]


def load_run(d):
    with open(os.path.join(d, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(d, "scenario.json")) as f:
        scenario = json.load(f)
    rows = {}
    for path in glob.glob(os.path.join(d, "*-seed*.jsonl")):
        name = os.path.basename(path)[:-len(".jsonl")]
        method, seed = name.rsplit("-seed", 1)
        with open(path) as f:
            rows[(method, int(seed))] = [json.loads(line) for line in f if line.strip()]
    return summary, scenario, rows


def trajectories(scenario, rows, method, seed, out):
    area = scenario["params"]["area_m"]
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    gts = [g["position_m"] for g in scenario["gts"]]
    eves = [e["position_m"] for e in scenario["eves"]]
    ax.scatter([g[0] for g in gts], [g[1] for g in gts], s=14, c="#444444", label="GT", zorder=3)
    ax.scatter([e[0] for e in eves], [e[1] for e in eves], s=60, c="#d62728", marker="x",
               label="Eve", zorder=4)
    slots = rows[(method, seed)]
    for k, u in enumerate(scenario["uavs"]):
        xs = [u["position_m"][0]] + [r["positions_m"][k][0] for r in slots]
        ys = [u["position_m"][1]] + [r["positions_m"][k][1] for r in slots]
        c = COLORS[k % len(COLORS)]
        ax.plot(xs, ys, "-", color=c, lw=1.6, label=f"UAV {k} (C={u['coverage_m']:.0f} m, N={u['capacity']})")
        ax.plot(xs[0], ys[0], "o", color=c, ms=6, mfc="white")
        ax.plot(xs[-1], ys[-1], "^", color=c, ms=8)
        ax.add_patch(plt.Circle((xs[-1], ys[-1]), u["coverage_m"], color=c, fill=False, ls="--", lw=1))
    ax.set_xlim(0, area)
    ax.set_ylim(0, area)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario['name']}: {method}, seed {seed} ({len(slots)} slots)\n"
                 "o start, ^ end, dashed: coverage at the end")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def per_slot(rows, out, title):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    methods = sorted({m for m, _ in rows})
    for i, m in enumerate(methods):
        seeds = sorted(s for mm, s in rows if mm == m)
        n = min(len(rows[(m, s)]) for s in seeds)
        sec = [statistics.mean(rows[(m, s)][t]["sum_secrecy_bps_hz"] for s in seeds) for t in range(n)]
        en = [statistics.mean(rows[(m, s)][t]["energy_j"] for s in seeds) for t in range(n)]
        c = COLORS[i % len(COLORS)]
        a1.plot(range(n), sec, "-o", ms=3, color=c, label=f"{m} (mean of {len(seeds)} seeds)")
        a2.plot(range(n), en, "-o", ms=3, color=c, label=m)
    a1.set_ylabel("sum secrecy rate (b/s/Hz)")
    a2.set_ylabel("swarm energy per slot (J)")
    a2.set_xlabel("slot")
    a1.set_title(title)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def bars(summary, out):
    runs = summary["runs"]
    methods = list(dict.fromkeys(r["method"] for r in runs))
    seeds = sorted({r["seed"] for r in runs})
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    for ax, key, label in zip(axes, ["cumulative_secrecy_bps_hz", "energy_j", "reward"],
                              ["cumulative secrecy (b/s/Hz)", "energy (J)", "episode reward"]):
        w = 0.8 / max(len(seeds), 1)
        for j, s in enumerate(seeds):
            vals = [next((r[key] for r in runs if r["method"] == m and r["seed"] == s), math.nan) for m in methods]
            ax.bar([i + (j - (len(seeds) - 1) / 2) * w for i in range(len(methods))], vals, w,
                   label=f"seed {s}", color=COLORS[j % len(COLORS)])
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels(methods, rotation=30, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{summary['scenario']}: methods across seeds ({summary['slots']} slots, precoder {summary['precoder']})")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


# The per-scale baselines of `scripts/train-scales --runs` (policy:scale-K-RUN).
SWEEP_RUN_NAMES = {"scratch": "ISAC-S2DC", "masac": "MASAC-S2DC", "isac-coupled": "ISAC (coupled)",
                   "masac-coupled": "MASAC (coupled)"}


def sweep(dirs, out):
    data = {}
    for d in dirs:
        summary, scenario, _ = load_run(d)
        nk = len(scenario["uavs"])
        own = "policy:" + scenario["name"]
        for r in summary["runs"]:
            # A scenario's own policies (policy:scale-6, policy:scale-6-masac on scale-6) are
            # one line each across N_K, named by the method they are.
            m = r["method"]
            if m == own:
                m = "policy (LLM-HeMARL, guided)"
            elif m.startswith(own + "-"):
                run = m[len(own) + 1:]
                m = "policy: " + SWEEP_RUN_NAMES.get(run, run)
            elif m == "sca":
                m = "sca (SCA-S2DC)"
            data.setdefault(m, {}).setdefault(nk, []).append(r)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 5.5))
    for i, (m, by) in enumerate(sorted(data.items())):
        nks = sorted(by)
        c = COLORS[i % len(COLORS)]
        for ax, key in ((a1, "cumulative_secrecy_bps_hz"), (a2, "energy_j")):
            mean = [statistics.mean(r[key] for r in by[n]) for n in nks]
            sd = [statistics.stdev(r[key] for r in by[n]) if len(by[n]) > 1 else 0 for n in nks]
            ax.errorbar(nks, mean, yerr=sd, fmt="-o", color=c, capsize=3, label=m)
    a1.set_xlabel("N_K (UAVs)")
    a2.set_xlabel("N_K (UAVs)")
    a1.set_ylabel("cumulative secrecy (b/s/Hz)")
    a2.set_ylabel("energy (J)")
    handles, labels = a1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    fig.suptitle("Swarm-size sweep (mean ± sd over seeds)")
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(out, dpi=120)
    plt.close(fig)


def training(dirs, out):
    groups = {}
    for d in dirs:
        with open(os.path.join(d, "adapt.csv")) as f:
            rows = list(csv.DictReader(f))
        groups.setdefault(os.path.basename(os.path.normpath(d)), []).append(rows)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, (name, runs) in enumerate(sorted(groups.items())):
        n = min(len(r) for r in runs)
        c = COLORS[i % len(COLORS)]
        for ax, key in ((a1, "reward"), (a2, "cumulative_secrecy_bps_hz")):
            vals = [[float(r[t][key]) for r in runs] for t in range(n)]
            mean = [statistics.mean(v) for v in vals]
            ax.plot(range(n), mean, "-o", ms=3, color=c,
                    label=f"{name} ({len(runs)} run{'s' if len(runs) > 1 else ''})")
            if len(runs) > 1:
                sd = [statistics.stdev(v) for v in vals]
                ax.fill_between(range(n), [m - s for m, s in zip(mean, sd)],
                                [m + s for m, s in zip(mean, sd)], color=c, alpha=0.2)
            # running mean over 5 episodes: the trend under the per-seed noise
            run = [statistics.mean(mean[max(0, t - 4):t + 1]) for t in range(n)]
            ax.plot(range(n), run, "--", color=c, lw=1)
    a1.set_ylabel("episode reward (mean UAV return)")
    a2.set_ylabel("cumulative secrecy (b/s/Hz)")
    for ax in (a1, a2):
        ax.set_xlabel("online episode")
        ax.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.suptitle("Online ISAC per run (mean and spread over its training seeds; "
                 "dashed: running mean of 5)")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def dagger(dirs, out, refs):
    """Per DAgger round (dagger/dagger.csv of each run): the greedy student's episode reward on
    the selection seeds, and its agreement with the teacher (new states before training, and
    along its own greedy path)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, d in enumerate(dirs):
        with open(os.path.join(d, "dagger", "dagger.csv")) as f:
            rows = list(csv.DictReader(f))
        c = COLORS[i % len(COLORS)]
        name = os.path.basename(os.path.normpath(d))
        rounds = [int(r["round"]) for r in rows]
        a1.plot(rounds, [float(r["reward"]) for r in rows], "-o", ms=3, color=c, label=name)
        held = [(int(r["round"]), float(r["on_policy_agreement"])) for r in rows
                if float(r["on_policy_agreement"]) >= 0]
        a2.plot([h[0] for h in held], [h[1] for h in held], "-o", ms=3, color=c,
                label=f"{name}: new states, before training")
        a2.plot(rounds, [float(r["greedy_agreement"]) for r in rows], ":", color=c,
                label=f"{name}: along the greedy path")
    for j, (label, value) in enumerate(refs):
        a1.axhline(value, color="0.4", ls=["--", "-.", ":"][j % 3], lw=1, label=label)
    a1.set_ylabel("greedy episode reward (selection seeds)")
    a2.set_ylabel("top-1 agreement with the teacher")
    a2.set_ylim(0, 1)
    for ax in (a1, a2):
        ax.set_xlabel("DAgger round")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("DAgger: the greedy student's reward and its agreement with the teacher per round")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["run", "sweep", "training", "dagger"])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--out", default=None)
    ap.add_argument("--method", default=None, help="method of the trajectory plot")
    ap.add_argument("--seed", type=int, default=None, help="seed of the trajectory plot")
    ap.add_argument("--ref", action="append", default=[],
                    help="dagger: a reference line LABEL=VALUE (e.g. a baseline's reward)")
    a = ap.parse_args()
    out = a.out or a.dirs[0]
    os.makedirs(out, exist_ok=True)
    if a.kind == "dagger":
        p = os.path.join(out, "dagger.png")
        refs = []
        for r in a.ref:
            label, _, value = r.rpartition("=")
            try:
                refs.append((label, float(value)))
            except ValueError:
                ap.error(f"--ref {r!r}: expected LABEL=NUMBER")
        dagger(a.dirs, p, refs)
        print(p)
        return
    if a.kind == "training":
        p = os.path.join(a.out or ".", "training.png")
        training(a.dirs, p)
        print(p)
        return
    if a.kind == "sweep":
        p = os.path.join(out, "sweep.png")
        sweep(a.dirs, p)
        print(p)
        return
    summary, scenario, rows = load_run(a.dirs[0])
    name = scenario["name"]
    method = a.method or sorted({m for m, _ in rows})[0]
    seed = a.seed if a.seed is not None else sorted(s for m, s in rows if m == method)[0]
    for path, fn in [(f"{name}-trajectories-{method}-seed{seed}.png",
                      lambda p: trajectories(scenario, rows, method, seed, p)),
                     (f"{name}-per-slot.png", lambda p: per_slot(rows, p, f"{name}: per-slot secrecy and energy")),
                     (f"{name}-bars.png", lambda p: bars(summary, p))]:
        full = os.path.join(out, path)
        fn(full)
        print(full)


if __name__ == "__main__":
    main()
