"""A loop that trains nothing but logs per-slot metrics to CSV: every UAV hovers, and each slot's
F, secrecy sum, energy and reward go to a CSV file (one row per slot).

    PYTHONPATH=build/python /usr/bin/python3 python/examples/log_metrics_csv.py --out hover.csv
"""
import argparse
import csv

import hetuav

HOVER = 4  # speed level 0, direction still


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-4uav")
    ap.add_argument("--precoder", default="mrt", help="s2dc, mrt, zf or direct")
    ap.add_argument("--seed", type=int, default=30)
    ap.add_argument("--out", default="metrics.csv")
    a = ap.parse_args()
    env = hetuav.parallel_env(scenario=a.scenario, precoder=a.precoder, seed=a.seed)
    env.reset()
    with open(a.out, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["slot", "objective_bps_hz", "secrecy_bps_hz", "energy_j", "mean_reward"])
        slot = 0
        while env.agents:
            _, rewards, _, _, infos = env.step({u: HOVER for u in env.agents})
            first = next(iter(infos.values()))
            w.writerow([slot, first["objective_bps_hz"], first["secrecy_bps_hz"],
                        sum(i["energy_j"] for i in infos.values()),
                        sum(rewards.values()) / len(rewards)])
            slot += 1
    print(f"{slot} slots -> {a.out}")


if __name__ == "__main__":
    main()
