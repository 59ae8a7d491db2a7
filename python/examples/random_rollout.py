"""A random-policy rollout in-process: each UAV draws among its admissible actions (the safe-action
mask parallel_env gives in infos) every slot; prints the episode's totals.

    PYTHONPATH=build/python /usr/bin/python3 python/examples/random_rollout.py --scenario scale-4
"""
import argparse

import hetuav


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-4uav")
    ap.add_argument("--precoder", default="mrt", help="s2dc, mrt, zf or direct")
    ap.add_argument("--seed", type=int, default=30)
    ap.add_argument("--slots", type=int, default=0, help="0: the scenario's")
    a = ap.parse_args()
    env = hetuav.parallel_env(scenario=a.scenario, precoder=a.precoder, seed=a.seed, slots=a.slots)
    _, infos = env.reset()
    while env.agents:
        actions = {u: env.action_space(u).sample(mask=infos[u]["action_mask"]) for u in env.agents}
        _, _, _, _, infos = env.step(actions)
    print(env.totals())


if __name__ == "__main__":
    main()
