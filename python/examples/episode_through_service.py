"""A short episode through the service: each slot, a policy plans the UAVs' moves (/v1/plan,
safe actions), the UAVs move there, and S2DC precodes the new positions (/v1/precode).

    scripts/run &                     # the service on 127.0.0.1:8080
    PYTHONPATH=build/python /usr/bin/python3 python/examples/episode_through_service.py \
        --policy paper-4uav --slots 10
"""
import argparse

import hetuav


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--policy", default="paper-4uav")
    ap.add_argument("--slots", type=int, default=10)
    ap.add_argument("--method", default="s2dc", help="s2dc, mrt, zf or direct")
    a = ap.parse_args()
    c = hetuav.Client(a.url)
    policy = next((p for p in c.policies() if p["name"] == a.policy), None)
    if policy is None:
        raise SystemExit(f"no policy {a.policy!r} on {a.url}")
    sc = c.scenario(policy["scenario"])
    uavs = [dict(u) for u in sc["uavs"]]
    total = 0.0
    previous = [None] * len(uavs)  # each UAV's last move: hetuav-tokens-v2 policies read it
    for slot in range(a.slots):
        asked = [u if m is None else {**u, "previous_action": m} for u, m in zip(uavs, previous)]
        plan = c.plan({"policy": a.policy, "area_m": sc["params"]["area_m"], "uavs": asked,
                       "gts": sc["gts"], "eves": sc["eves"]})
        for u, act in zip(uavs, plan["actions"]):
            u["position_m"] = act["next_position_m"]
        previous = [act["action"] for act in plan["actions"]]
        answer = c.precode({"uavs": uavs, "gts": sc["gts"], "eves": sc["eves"],
                            "antennas": sc["params"]["antennas"], "channel_seed": slot,
                            "options": {"method": a.method}})
        total += answer["objective_bps_hz"]
        moves = " ".join(f'{act["direction"]}@{act["speed_mps"]:.0f}' for act in plan["actions"])
        print(f"slot {slot:3d}  F {answer['objective_bps_hz']:7.3f} b/s/Hz  "
              f"{answer['solver']['solve_ms']:7.1f} ms  moves {moves}")
    print(f"sum of F over {a.slots} slots: {total:.3f} b/s/Hz")


if __name__ == "__main__":
    main()
