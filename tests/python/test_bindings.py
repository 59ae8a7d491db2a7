"""hetuav's in-process bindings (hetuav._core) and parallel_env: the same answers as the CLI and
the harness, PettingZoo's ParallelEnv conventions, and ValueError (never a crash) for bad
arguments."""
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np

import hetuav  # PYTHONPATH=build/python: fails when the package or its bindings were not built

CLI = os.environ.get("HETUAV_CLI_BIN", "build/bin/hetuav")
SIM = os.environ.get("HETUAV_SIM_BIN", "build/bin/hetuav-sim")
SCENARIOS_DIR = os.environ.get("HETUAV_SCENARIOS_DIR", "scenarios")
HOVER = 4  # speed level 0, direction still

SMALL = {
    "uavs": [{"position_m": [100, 100, 100], "coverage_m": 60, "capacity": 2},
             {"position_m": [160, 100, 100], "coverage_m": 60, "capacity": 1}],
    "gts": [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]}, {"position_m": [170, 90, 0]}],
    "eves": [{"position_m": [130, 100, 0]}],
    "channel_seed": 7,
}


def without_timing(answer):
    answer["solver"].pop("solve_ms", None)
    return answer


class BindingsTest(unittest.TestCase):
    def cli_precode(self, request):
        p = subprocess.run([CLI, "precode"], input=json.dumps(request).encode(), capture_output=True,
                           timeout=120, check=True)
        return json.loads(p.stdout)

    def test_precode_equals_the_cli(self):
        sc = hetuav.scenario("scale-2", SCENARIOS_DIR)
        requests = [SMALL, {**SMALL, "options": {"method": "zf"}},
                    {"antennas": sc["params"]["antennas"], "uavs": sc["uavs"], "gts": sc["gts"],
                     "eves": sc["eves"], "channel_seed": 31}]
        for request in requests:
            with self.subTest(request=str(request)[:60]):
                self.assertEqual(without_timing(hetuav.precode(request)),
                                 without_timing(self.cli_precode(request)))

    def test_numpy_in_and_out(self):
        # Explicit channels as complex NumPy arrays in; the precoders as complex arrays out.
        rng = np.random.default_rng(5)
        gt = (rng.standard_normal((1, 2, 2)) + 1j * rng.standard_normal((1, 2, 2))) * 1e-5
        eve = (rng.standard_normal((1, 1, 2)) + 1j * rng.standard_normal((1, 1, 2))) * 1e-7
        req = {"uavs": [{"position_m": np.array([100.0, 100.0, 100.0]), "coverage_m": np.float64(60),
                         "capacity": np.int64(2)}],
               "gts": [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]}],
               "eves": [{"position_m": [130, 100, 0]}],
               "channels": {"gt": gt, "eve": eve}, "options": {"method": "zf"}}
        answer = hetuav.precode(req)
        (u,) = hetuav.precoder_arrays(answer)
        self.assertEqual(u["private"].shape, (2, 2))
        self.assertEqual(u["private"].dtype, np.complex128)
        self.assertEqual(u["common"].shape, (2,))
        # The arrays go back in as they came out: the evaluation reproduces the answer's F.
        ev = hetuav.evaluate({**{k: v for k, v in req.items() if k != "options"},
                              "precoders": [{"common": u["common"], "private": u["private"]}]})
        self.assertEqual(ev["objective_bps_hz"], answer["objective_bps_hz"])
        with self.assertRaisesRegex(ValueError, "request"):
            hetuav.precode({**SMALL, "channel_seed": object()})
        # Complex NumPy scalars (and Python complex) as [re, im].
        pre = hetuav.precode({**SMALL, "options": {"method": "mrt"}})
        as_complex = lambda vec: [np.complex128(re + 1j * im) for re, im in vec]  # noqa: E731
        ev = hetuav.evaluate({**SMALL, "precoders": [
            {"common": [complex(re, im) for re, im in u["common"]],
             "private": [as_complex(p) for p in u["private"]]} for u in pre["uavs"]]})
        self.assertEqual(ev["objective_bps_hz"], pre["objective_bps_hz"])

    def test_evaluate_reproduces_the_objective(self):
        pre = hetuav.precode({**SMALL, "options": {"method": "mrt"}})
        ev = hetuav.evaluate({**SMALL, "precoders": [{"common": u["common"], "private": u["private"]}
                                                      for u in pre["uavs"]]})
        self.assertEqual(ev["objective_bps_hz"], pre["objective_bps_hz"])

    def test_plan_in_process(self):
        policies = os.environ.get("HETUAV_TEST_POLICY_DIR", "build/test-policies")
        sc = hetuav.scenario("paper-4uav", SCENARIOS_DIR)
        req = {"policy": "testpol", "area_m": sc["params"]["area_m"], "uavs": sc["uavs"],
               "gts": sc["gts"], "eves": sc["eves"]}
        out = hetuav.plan(req, policies)
        self.assertEqual(len(out["actions"]), 4)
        with self.assertRaisesRegex(ValueError, "unknown_policy at /policy"):
            hetuav.plan({**req, "policy": "nope"}, policies)
        with self.assertRaisesRegex(ValueError, "policies_dir"):
            hetuav.plan(req, "/no/such/dir")

    def test_bad_requests_raise_value_error_with_code_and_pointer(self):
        with self.assertRaisesRegex(ValueError, "invalid_type at /uavs/0/coverage_m"):
            hetuav.precode({**SMALL, "uavs": [{**SMALL["uavs"][0], "coverage_m": "60"}]})
        with self.assertRaisesRegex(ValueError, "request must be a dict"):
            hetuav.precode("uavs")
        with self.assertRaisesRegex(ValueError, "scenario"):
            hetuav.scenario("no-such-scenario", SCENARIOS_DIR)


class ParallelEnvTest(unittest.TestCase):
    def sim_hover(self, seed, precoder, slots):
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([SIM, "--local", "--scenario", "paper-4uav", "--scenarios-dir", SCENARIOS_DIR,
                            "--seeds", str(seed), "--methods", "hover", "--precoder", precoder,
                            "--slots", str(slots), "--out", out, "--no-progress"],
                           check=True, capture_output=True, timeout=300)
            with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
                return json.load(f)["runs"][0]

    def hover_episode(self, seed, precoder, slots):
        env = hetuav.parallel_env(scenario="paper-4uav", precoder=precoder, seed=seed, slots=slots,
                                  scenarios_dir=SCENARIOS_DIR)
        env.reset()
        reward = energy = 0.0
        while env.agents:
            _, rewards, _, _, infos = env.step({a: HOVER for a in env.agents})
            reward += sum(rewards.values()) / len(rewards)
            energy += sum(i["energy_j"] for i in infos.values())
        return env, reward, energy

    def test_a_hover_episode_equals_the_harness(self):
        for seed, precoder, slots in ((30, "mrt", 0), (41, "s2dc", 4)):
            with self.subTest(seed=seed, precoder=precoder):
                env, reward, energy = self.hover_episode(seed, precoder, slots)
                run = self.sim_hover(seed, precoder, slots)
                totals = env.totals()
                for key in ("reward", "energy_j", "cumulative_secrecy_bps_hz", "collisions",
                            "out_of_area"):
                    self.assertEqual(totals[key], run[key], key)
                self.assertAlmostEqual(reward, run["reward"], delta=1e-9 * max(1.0, abs(reward)))
                self.assertAlmostEqual(energy, run["energy_j"], delta=1e-9 * energy)

    def test_parallel_api_conventions(self):
        # The checks of PettingZoo's parallel_api_test (PettingZoo itself is not installed).
        env = hetuav.parallel_env(scenario="paper-4uav", precoder="mrt", seed=3, slots=5,
                                  scenarios_dir=SCENARIOS_DIR)
        self.assertEqual(env.possible_agents, ["uav_0", "uav_1", "uav_2", "uav_3"])
        self.assertEqual(env.agents, [])
        obs, infos = env.reset(seed=3)
        self.assertEqual(env.agents, env.possible_agents)
        self.assertEqual(set(obs), set(env.agents))
        self.assertEqual(set(infos), set(env.agents))
        steps = 0
        while env.agents:
            for a in env.agents:
                self.assertTrue(env.observation_space(a).contains(obs[a]), a)
                self.assertEqual(infos[a]["action_mask"].shape, (env.action_space(a).n,))
                self.assertEqual(infos[a]["action_mask"].dtype, np.int8)
            live = list(env.agents)
            actions = {a: env.action_space(a).sample(mask=infos[a]["action_mask"]) for a in live}
            for a in live:
                self.assertTrue(env.action_space(a).contains(actions[a]))
            obs, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
            for d in (obs, rewards, terminations, truncations, infos):
                self.assertEqual(set(d), set(live))
            self.assertTrue(all(isinstance(r, float) for r in rewards.values()))
            # Masked actions never leave the area (simultaneous moves may still meet).
            self.assertFalse(any(i["out_of_area"] for i in infos.values()))
        self.assertEqual(steps, 5)
        self.assertTrue(all(truncations.values()))
        self.assertFalse(any(terminations.values()))
        with self.assertRaisesRegex(ValueError, "ended"):
            env.step({"uav_0": HOVER})
        # reset starts over, with the same observations for the same seed.
        first, _ = env.reset(seed=3)
        again, _ = env.reset(seed=3)
        for a in env.agents:
            np.testing.assert_array_equal(first[a], again[a])

    def test_planners_drive_the_environment_as_the_harness_does(self):
        # The expert's episode in-process equals hetuav-sim --local --methods expert.
        env = hetuav.parallel_env(scenario="paper-4uav", precoder="mrt", seed=30,
                                  scenarios_dir=SCENARIOS_DIR)
        expert = hetuav.heuristic_expert("paper-4uav", SCENARIOS_DIR)
        env.reset()
        while env.agents:
            env.step(dict(zip(env.agents, expert.act(env.state().tolist()))))
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([SIM, "--local", "--scenario", "paper-4uav", "--scenarios-dir", SCENARIOS_DIR,
                            "--seeds", "30", "--methods", "expert", "--precoder", "mrt", "--out", out,
                            "--no-progress"], check=True, capture_output=True, timeout=300)
            with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
                run = json.load(f)["runs"][0]
        self.assertEqual(env.totals()["reward"], run["reward"])
        self.assertEqual(env.totals()["energy_j"], run["energy_j"])
        sca = hetuav.sca_planner("paper-4uav", SCENARIOS_DIR)
        self.assertEqual(len(sca.act(env.state().tolist())), 4)
        with self.assertRaisesRegex(ValueError, "positions"):
            expert.act([[0, 0]])

    def test_v2_observations_carry_the_previous_moves(self):
        env = hetuav.parallel_env(scenario="paper-4uav", precoder="mrt", seed=3, slots=3,
                                  scenarios_dir=SCENARIOS_DIR, observation="hetuav-tokens-v2")
        v1 = hetuav.parallel_env(scenario="paper-4uav", precoder="mrt", seed=3, slots=3,
                                 scenarios_dir=SCENARIOS_DIR)
        obs, _ = env.reset()
        obs1, _ = v1.reset()
        self.assertEqual(obs["uav_0"].shape[1], 15)
        self.assertTrue(env.observation_space("uav_0").contains(obs["uav_0"]))
        np.testing.assert_array_equal(obs["uav_0"][:, :8], obs1["uav_0"])  # v1's columns first
        self.assertFalse(obs["uav_0"][:, 10:12].any())  # nobody has moved yet
        east_top = 4 * 5 + 3  # top speed level, +x
        obs, *_ = env.step({"uav_0": east_top, "uav_1": HOVER, "uav_2": HOVER, "uav_3": HOVER})
        self.assertEqual(obs["uav_0"][0, 10], 1.0)  # its own velocity / the top speed
        self.assertEqual(obs["uav_1"][1, 10], 1.0)  # UAV 0 seen by UAV 1
        self.assertFalse(obs["uav_1"][0, 10:12].any())
        with self.assertRaisesRegex(ValueError, "observation"):
            hetuav.parallel_env(precoder="mrt", scenarios_dir=SCENARIOS_DIR, observation="v3")

    def test_bad_arguments_raise_value_error(self):
        for kwargs, word in (({"scenario": "no-such"}, "scenario"), ({"precoder": "sdp"}, "precoder"),
                             ({"slots": -1}, "slots"), ({"max_iterations": 0}, "max_iterations"),
                             ({"seed": -3}, "seed")):
            with self.subTest(word=word):
                with self.assertRaisesRegex(ValueError, word):
                    hetuav.parallel_env(scenarios_dir=SCENARIOS_DIR, **{"precoder": "mrt", **kwargs})
        env = hetuav.parallel_env(precoder="mrt", slots=2, scenarios_dir=SCENARIOS_DIR)
        env.reset()
        with self.assertRaisesRegex(ValueError, "actions"):
            env.step({a: 99 for a in env.agents})
        with self.assertRaisesRegex(ValueError, "no action for uav_3"):
            env.step({a: HOVER for a in env.agents[:3]})
        with self.assertRaisesRegex(ValueError, "unknown agents"):
            env.step({**{a: HOVER for a in env.agents}, "uav_9": HOVER})


if __name__ == "__main__":
    unittest.main()
