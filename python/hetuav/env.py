"""The episode environment with PettingZoo's ParallelEnv API, one agent per UAV.

    env = hetuav.parallel_env(scenario="paper-4uav", precoder="mrt", seed=30)
    observations, infos = env.reset()
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

Observations are each UAV's entity tokens (itself, the other UAVs, the GTs, the Eves;
docs/model.md section 10.4): tokens x 8 float32 in hetuav-tokens-v1 (the default), tokens x 15
with observation="hetuav-tokens-v2" (adds offsets in coverage radii, previous velocities and
the GT claims). Actions are the 25-action index. infos[agent] holds the
slot's energy_j, the swarm's secrecy sum and F, the UAV's out_of_area and collision flags, and
action_mask (int8): its admissible actions for the next slot given the others' current positions
(the safe-action rule of /v1/plan). A masked action never leaves the area; since the agents move
at once, two masked moves toward each other can still meet (/v1/plan, which decides the UAVs in
index order, rules that out). An
episode ends by its slot count: every agent is truncated. Spaces are Gymnasium's when gymnasium
is importable, else stand-ins with n / shape and sample(). PettingZoo itself is not imported."""
import numpy as np

from .core import _ext


class _Discrete:
    def __init__(self, n, seed=None):
        self.n = n
        self._rng = np.random.default_rng(seed)

    def sample(self, mask=None):
        if mask is not None:
            return int(self._rng.choice(np.flatnonzero(mask)))
        return int(self._rng.integers(self.n))

    def contains(self, x):
        return isinstance(x, (int, np.integer)) and 0 <= int(x) < self.n


class _Box:
    def __init__(self, shape, seed=None):
        self.shape = shape
        self.dtype = np.float32
        self._rng = np.random.default_rng(seed)

    def sample(self):
        return self._rng.standard_normal(self.shape).astype(np.float32)

    def contains(self, x):
        return isinstance(x, np.ndarray) and x.shape == self.shape and x.dtype == np.float32


def _spaces(tokens, features, actions):
    try:
        import gymnasium
        return (gymnasium.spaces.Box(-np.inf, np.inf, (tokens, features), np.float32),
                gymnasium.spaces.Discrete(actions))
    except ImportError:
        return _Box((tokens, features)), _Discrete(actions)


class parallel_env:  # noqa: N801 (PettingZoo's constructor name)
    metadata = {"name": "hetuav_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, scenario="paper-4uav", precoder="s2dc", seed=0, slots=0,
                 max_iterations=30, deadline_ms=None, scenarios_dir="",
                 observation="hetuav-tokens-v1"):
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        self._env = _ext().Env(scenario, precoder, int(slots), int(max_iterations), deadline_ms,
                               scenarios_dir, observation)
        self._seed = int(seed)
        self.possible_agents = [f"uav_{k}" for k in range(self._env.uavs)]
        self.agents = []
        obs_space, act_space = _spaces(self._env.tokens, self._env.features, self._env.actions)
        self._observation_spaces = {a: obs_space for a in self.possible_agents}
        self._action_spaces = {a: act_space for a in self.possible_agents}
        self.render_mode = None

    @property
    def num_agents(self):
        return len(self.agents)

    @property
    def max_num_agents(self):
        return len(self.possible_agents)

    def observation_space(self, agent):
        return self._observation_spaces[agent]

    def action_space(self, agent):
        return self._action_spaces[agent]

    def reset(self, seed=None, options=None):
        """(observations, infos) of a new episode; seed: the channel seed (default: the
        constructor's)."""
        if seed is not None:
            if not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
            self._seed = int(seed)
        obs = self._env.reset(self._seed)
        self.agents = list(self.possible_agents)
        masks = self._env.masks()
        infos = {a: {"action_mask": masks[k]} for k, a in enumerate(self.agents)}
        return dict(zip(self.agents, obs)), infos

    def step(self, actions):
        """One slot: every live agent's action (a dict agent -> index)."""
        if not self.agents:
            raise ValueError("step: the episode has ended; call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions: no action for {', '.join(missing)}")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:
            raise ValueError(f"actions: unknown agents {', '.join(map(str, unknown))}")
        obs, rewards, done, infos = self._env.step([int(actions[a]) for a in self.agents])
        agents = self.agents
        if done:
            self.agents = []
        return (dict(zip(agents, obs)), {a: float(r) for a, r in zip(agents, rewards)},
                {a: False for a in agents}, {a: bool(done) for a in agents},
                dict(zip(agents, infos)))

    def totals(self):
        """The episode's totals so far (as hetuav-sim reports them)."""
        return self._env.totals()

    def state(self):
        """The UAVs' positions (m)."""
        return np.array(self._env.positions())

    def render(self):
        return None

    def close(self):
        pass
