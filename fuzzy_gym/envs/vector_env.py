"""The native vector env: N FuzzyNav worlds stepped in one call (``gym.make_vec``'s
``vector_entry_point`` of every FuzzyNav id).

Each sub-env is a :class:`~fuzzy_gym.envs.nav_env.FuzzyNavEnv` (its map, events, start and
goal, its pymunk world); the step of every robot in free flight (nothing within reach of its
step, the pymunk joints at rest) is one compiled call over all of them
(:func:`~fuzzy_gym.envs.vector_kernels.vector_step`: physics, lidar, observation, reward,
termination), equal bit for bit to the single env's step; any other robot (one near an
obstacle, touching, with events still to fire, or rendering) takes its own env's step, its
pymunk world first set to the batched state. ``docs/env.md`` ("The vector env") gives the
autoreset mode, the seeding and the equality rule (and its one exception: a contact right
after compiled steps, whose pymunk broadphase history is not the single env's).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.error import ClosedEnvironmentError
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from fuzzy_gym.checks import positive_int
from fuzzy_gym.envs import vector_kernels as vk
from fuzzy_gym.envs.nav_env import FuzzyNavEnv

__all__ = ["FuzzyNavVectorEnv", "make_vector_env"]

# make_vec's own keyword arguments, kept in the vector env's spec but not a single env's
_VECTOR_KWARGS = ("num_envs", "vectorization_mode", "vector_kwargs", "wrappers",
                  "autoreset_mode", "max_episode_steps")
_BASE_KEYS = ("is_success", "collision", "cost", "distance_to_goal", "clearance", "rewards",
              "events")


class FuzzyNavVectorEnv(VectorEnv):
    """``num_envs`` FuzzyNav envs of the same arguments (``FuzzyNavEnv``'s, class doc
    "Arguments") as one Gymnasium ``VectorEnv``.

    ``reset(seed=s)`` resets sub-env ``k`` with seed ``s + k`` (a list gives each its own;
    None draws fresh ones), as ``SyncVectorEnv`` does, so sub-env ``k`` has the map, start,
    goal and trajectory of ``gym.make(ID)`` reset with that seed. ``autoreset_mode``:
    ``NEXT_STEP`` (default: the step after an episode ends resets that sub-env, its reward 0,
    not terminated or truncated), ``SAME_STEP`` (reset at once; ``final_obs`` and
    ``final_info`` in ``info``) or ``DISABLED`` (``reset(options={"reset_mask": m})``).
    Episodes truncate at the sub-env's ``max_steps`` (the ids' ``TimeLimit``), and at
    ``max_episode_steps`` if given. ``info`` is batched as Gymnasium's vector envs batch it
    (each key an array with its ``_key`` mask). ``render()`` draws sub-env 0 (the only one
    made with ``render_mode``). With ``num_maps`` the sub-envs share one map cache. After
    ``close()``, ``reset``, ``step`` and ``render`` raise Gymnasium's
    ``ClosedEnvironmentError`` (as ``AsyncVectorEnv`` does).

    Batched read-only state: :attr:`robot_pose`, :attr:`robot_velocity`, :attr:`goal`,
    :attr:`lidar_ranges`; :meth:`sub_env` gives sub-env ``k`` itself (its scenario, obstacles,
    map seed), its state brought up to date.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, *, autoreset_mode: str | AutoresetMode = "NextStep",
                 max_episode_steps: int | None = None, **kwargs: Any):
        self.num_envs = positive_int("num_envs", num_envs)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode: must be one of "
                             f"{[m.value for m in AutoresetMode]}, got {autoreset_mode!r}"
                             ) from None
        self._limit = None if max_episode_steps is None else positive_int(
            "max_episode_steps", max_episode_steps)
        self.render_mode = kwargs.pop("render_mode", None)
        first = FuzzyNavEnv(render_mode=self.render_mode, **kwargs)
        if first.num_maps is not None and kwargs.get("map_cache") is None:
            kwargs["map_cache"] = first._map_cache  # one cache: each map built once
        self.envs = [first] + [FuzzyNavEnv(**kwargs) for _ in range(self.num_envs - 1)]
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._allocate(first)
        for k in range(self.num_envs):
            self._pull(k)

    # --- Gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset every sub-env (or those of ``options["reset_mask"]``), sub-env ``k`` with
        seed ``seed + k`` (class doc)."""
        self._check_open("reset")
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + k for k in range(n)]
            super().reset(seed=int(seed))  # the vector env's own np_random, as VectorEnv seeds it
        else:
            if isinstance(seed, (str, bytes)) or not hasattr(seed, "__len__"):
                raise TypeError(f"seed: expected an int, a list of {n} seeds (num_envs) or None, "
                                f"got {seed!r:.40}")
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: a list of {n} seeds (num_envs), got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                  and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options: reset_mask must be a ({n},) bool array with a True")
        infos = self._new_infos()
        for k in np.flatnonzero(mask):
            obs, info = self.envs[k].reset(seed=seeds[k], options=options or None)
            self._after_reset(k, obs, info, infos)
        out = self._gather(mask)
        return out[0], self._infos(out, infos)

    def step(self, actions):
        self._check_open("step")
        n = self.num_envs
        acts = np.asarray(actions, dtype=np.float64)
        if acts.shape != (n, 2):
            raise ValueError(f"actions: expected shape ({n}, 2), got {acts.shape}")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._any_done:
            raise ValueError("actions: a sub-env whose episode ended was not reset "
                             "(autoreset_mode Disabled: reset it with options reset_mask)")
        resetting = self._autoreset if mode == AutoresetMode.NEXT_STEP else self._no_reset
        b = self._buf
        m = vk.vector_step(acts, self._eligible, resetting, self._limit or 0, self._state,
                           self._params, self._segments, self._n_segments, self._cos,
                           self._sin, self._lidar_range, self._goal_obs, self._sparse,
                           self._coefs, self._ranges, self._hits, b["obs"], b["robot"],
                           b["achieved"], b["desired"], b["terms"], b["stepped"], self._stale,
                           self._todo, b["rewards"], b["terminated"], b["truncated"],
                           b["success"], b["collision"], b["cost"], b["clearance"])
        if m < 0:
            raise ValueError("actions: must be finite")
        infos = self._new_infos()
        for k in self._todo[:m].tolist():
            self._slow_step(k, acts[k], infos)
        if self._any_done and mode == AutoresetMode.NEXT_STEP:
            for k in np.flatnonzero(resetting).tolist():
                obs, info = self.envs[k].reset()
                self._after_reset(k, obs, info, infos)
        every = self._every
        out = self._gather(every)
        if mode == AutoresetMode.SAME_STEP and out[-1]:
            out = self._same_step_resets(out, infos)
        return out[0], out[1], out[2], out[3], self._infos(out, infos)

    def render(self):
        """The frame of sub-env 0 (None without ``render_mode``)."""
        self._check_open("render")
        return self.sub_env(0).render()

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

    def _check_open(self, what: str) -> None:
        if self.closed:
            raise ClosedEnvironmentError(f"{what}: the vector env was closed (close())")

    def sub_spec(self, k: int) -> EnvSpec | None:
        """The spec of ``gym.make(ID, **kwargs)`` for sub-env ``k`` (what SB3's ``DummyVecEnv``
        of single envs gives for ``get_attr("spec")``): the vector env's spec (``make_vec``
        sets it; None for a vector env made directly) without the vector arguments, the
        sub-env's time limit as ``max_episode_steps`` (``max_episode_steps`` if given)."""
        if not 0 <= k < self.num_envs:
            raise ValueError(f"k: a sub-env index in [0, {self.num_envs}), got {k}")
        spec = self.spec
        if spec is None:
            return None
        kwargs = {key: v for key, v in spec.kwargs.items() if key not in _VECTOR_KWARGS}
        return dataclasses.replace(
            spec, kwargs=kwargs, max_episode_steps=self._limit or self.envs[k].max_steps,
            order_enforce=True, disable_env_checker=False, additional_wrappers=())

    # --- batched state ---------------------------------------------------------------------

    @property
    def robot_pose(self) -> np.ndarray:
        """``(N, 3)``: each robot's ``x, y`` (m) and heading (rad, in ``[-pi, pi)``)."""
        s = self._state
        heading = np.array([(a + np.pi) % (2.0 * np.pi) - np.pi
                            for a in s[:, vk.ANG].tolist()])
        return np.column_stack([s[:, vk.X], s[:, vk.Y], heading])

    @property
    def robot_velocity(self) -> np.ndarray:
        """``(N, 2)``: each robot's forward speed (m/s) and turn rate (rad/s)."""
        return self._state[:, [vk.V, vk.W]].copy()

    @property
    def goal(self) -> np.ndarray:
        """``(N, 2)``: each sub-env's goal (m)."""
        return self._params[:, [vk.GX, vk.GY]].copy()

    @property
    def lidar_ranges(self) -> np.ndarray:
        """``(N, n_beams)``: each robot's last lidar ranges (m)."""
        return self._ranges.copy()

    def sub_env(self, k: int) -> FuzzyNavEnv:
        """Sub-env ``k`` with its state (pose, motors, counters) brought up to date: read it,
        do not step or reset it (the vector env does)."""
        if not 0 <= k < self.num_envs:
            raise ValueError(f"k: a sub-env index in [0, {self.num_envs}), got {k}")
        self._push(k)
        return self.envs[k]

    # --- the batched arrays ----------------------------------------------------------------

    def _allocate(self, first: FuzzyNavEnv) -> None:
        n, nb = self.num_envs, first.n_beams
        self._state = np.zeros((n, len(vk.STATE)))
        self._params = np.zeros((n, len(vk.PARAMS)))
        self._segments = np.zeros((n, 64, 4))
        self._n_segments = np.zeros(n, dtype=np.int64)
        self._scene_of: list[Any] = [None] * n  # the segments array packed for each sub-env
        self._ranges = np.full((n, nb), first.lidar_range)
        self._hits = np.full((n, nb), -1, dtype=np.int64)
        for k, env in enumerate(self.envs):  # each env's lidar writes into its row
            self._ranges[k] = env._ranges
            env._ranges, env._hits = self._ranges[k], self._hits[k]
        self._cos = np.ascontiguousarray(np.cos(first.beam_angles))
        self._sin = np.ascontiguousarray(np.sin(first.beam_angles))
        self._lidar_range = float(first.lidar_range)
        self._goal_obs = first.obs_type == "goal"
        self._sparse = first.reward_type == "sparse"
        self._reward_keys = first._reward_keys
        self._coefs = np.array([first.PROGRESS_COEF, first.SUCCESS_BONUS, first.TIME_PENALTY])
        self._eligible = np.zeros(n, dtype=bool)
        self._stale = np.zeros(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)  # ended: reset at the next step
        self._any_done = False
        self._no_reset = np.zeros(n, dtype=bool)
        self._every = np.ones(n, dtype=bool)
        self._todo = np.zeros(n, dtype=np.int64)
        self._no_events = np.empty(n, dtype=object)
        self._no_events.fill(())
        self._clean = np.zeros(n, dtype=np.int64)  # contact-free physics steps since contact
        self._joints: list[tuple] = [()] * n
        goal = self._goal_obs
        self._buf = {
            "obs": np.zeros((n, 1 if goal else nb + 5), np.float32),
            "robot": np.zeros((n, nb + 4 if goal else 1), np.float32),
            "achieved": np.zeros((n, 2), np.float32),
            "desired": np.zeros((n, 2), np.float32),
            "terms": np.zeros((n, 4)),
            "stepped": np.zeros(n, dtype=bool),
            "rewards": np.zeros(n),
            "terminated": np.zeros(n, dtype=bool),
            "truncated": np.zeros(n, dtype=bool),
            "success": np.zeros(n, dtype=bool),
            "clearance": np.zeros(n),
            "collision": np.zeros(n, dtype=bool),
            "cost": np.zeros(n),
        }

    def _pull(self, k: int) -> None:
        """Read sub-env ``k``'s state (after its own reset or step) into the arrays."""
        env = self.envs[k]
        ph = env._physics
        s, p = self._state[k], self._params[k]
        s[vk.X], s[vk.Y] = ph.body.position
        s[vk.ANG] = ph.body.angle
        s[vk.CX], s[vk.CY] = ph.ctrl.position
        s[vk.CANG] = ph.ctrl.angle
        s[vk.VX], s[vk.VY] = ph.body.velocity
        s[vk.VA] = ph.body.angular_velocity
        s[vk.V], s[vk.W] = ph.v, ph.w
        s[vk.CLEAR], s[vk.DIST] = env._clearance, env._distance
        s[vk.STEPS], s[vk.REACHED] = env.step_count, float(env._reached)
        p[vk.MAXV], p[vk.MAXW], p[vk.DV], p[vk.DW] = ph.max_speed, ph.max_turn_rate, ph.dv, ph.dw
        p[vk.DT], p[vk.H], p[vk.NSUB], p[vk.RADIUS] = ph.dt, ph.h, ph.n_sub, env._radius
        p[vk.GX], p[vk.GY] = env._goal_x, env._goal_y
        layout = env._layout
        p[vk.TOL2], p[vk.INVD] = layout.tol2, layout.inv_diag
        p[vk.G32X], p[vk.G32Y] = getattr(layout, "goal32", (0.0, 0.0))
        p[vk.MAXSTEPS] = env.max_steps
        self._pack_scene(k, env._scene.segments)
        self._stale[k] = False
        self._eligible[k] = self._free_ok(k)

    def _free_ok(self, k: int) -> bool:
        """Whether sub-env ``k``'s next step may run in the compiled kernel (module doc of
        :mod:`~fuzzy_gym.envs.vector_kernels`); the kernel checks the clearance."""
        env = self.envs[k]
        ev = env._events
        if env.render_mode is not None or ev.pending or ev.fired or ev.waiting or (
                ev.refused) or env._physics.contact:
            return False
        if self._clean[k] < env._physics.space.collision_persistence:
            return False  # a cached contact of pymunk's could be reused
        return all(j.impulse == 0.0 for j in self._joints[k])

    def _pack_scene(self, k: int, segments: np.ndarray) -> None:
        if self._scene_of[k] is segments:
            return
        m = len(segments)
        if m > self._segments.shape[1]:
            grown = np.zeros((self.num_envs, 2 * m, 4))
            grown[:, :self._segments.shape[1]] = self._segments
            self._segments = grown
        self._segments[k, :m] = segments
        self._n_segments[k] = m
        self._scene_of[k] = segments

    def _push(self, k: int) -> None:
        """Write the batched state of sub-env ``k`` into its env and pymunk world (after steps
        taken in the kernel)."""
        if not self._stale[k]:
            return
        env, s = self.envs[k], self._state[k]
        ph = env._physics
        vel, w = (s[vk.VX], s[vk.VY]), s[vk.VA]
        ph.body.position, ph.body.angle = (s[vk.X], s[vk.Y]), s[vk.ANG]
        ph.body.velocity, ph.body.angular_velocity = vel, w
        ph.ctrl.position, ph.ctrl.angle = (s[vk.CX], s[vk.CY]), s[vk.CANG]
        ph.ctrl.velocity, ph.ctrl.angular_velocity = vel, w
        ph.v, ph.w = s[vk.V], s[vk.W]
        env._x, env._y = s[vk.X], s[vk.Y]
        env._heading = (s[vk.ANG] + np.pi) % (2.0 * np.pi) - np.pi
        env._clearance, env._distance = s[vk.CLEAR], s[vk.DIST]
        env.step_count, env._reached = int(s[vk.STEPS]), bool(s[vk.REACHED])
        self._stale[k] = False

    # --- steps and resets of one sub-env -----------------------------------------------------

    def _slow_step(self, k: int, action: np.ndarray, infos: dict) -> None:
        """Sub-env ``k``'s own step (pymunk, events, rendering)."""
        self._push(k)
        env = self.envs[k]
        obs, reward, terminated, truncated, info = env.step(action)
        contact = env._physics.contact
        self._clean[k] = 0 if contact else self._clean[k] + env._physics.n_sub
        if self._limit is not None and env.step_count >= self._limit:
            truncated = True
        self._pull(k)
        b = self._buf
        b["rewards"][k], b["terminated"][k], b["truncated"][k] = reward, terminated, truncated
        self._put(k, obs, info, infos)

    def _after_reset(self, k: int, obs: Any, info: dict, infos: dict) -> None:
        env = self.envs[k]
        self._joints[k] = tuple(env._physics.space.constraints)
        self._clean[k] = env._physics.space.collision_persistence  # a new space
        self._pull(k)
        b = self._buf
        b["rewards"][k], b["terminated"][k], b["truncated"][k] = 0.0, False, False
        self._put(k, obs, info, infos)

    def _same_step_resets(self, out: tuple, infos: dict) -> tuple:
        """``SAME_STEP``: the final observation and info of each ended episode, then its reset;
        the outputs gathered again, with the steps' rewards and ends."""
        final = self._infos(out, {"events": infos["events"].copy(),
                                  "extra": dict(infos["extra"])})
        extra: dict = {}
        done = out[2] | out[3]
        for k in np.flatnonzero(done).tolist():
            one_obs = ({key: v[k] for key, v in out[0].items()} if self._goal_obs
                       else out[0][k])
            extra = self._add_info(extra, {"final_obs": one_obs, "final_info": _row(final, k)},
                                   k)
            _drop_row(infos["extra"], k)  # the reset's info replaces the step's
            obs, info = self.envs[k].reset()
            self._after_reset(k, obs, info, infos)
        b = self._buf
        b["rewards"][:], b["terminated"][:], b["truncated"][:] = out[1], out[2], out[3]
        again = self._gather(self._every)
        infos["extra"].update(extra)
        return again

    def _put(self, k: int, obs: Any, info: dict, infos: dict) -> None:
        """Write one sub-env's observation and info into row ``k``."""
        b = self._buf
        if self._goal_obs:
            b["robot"][k] = obs["observation"]
            b["achieved"][k] = obs["achieved_goal"]
            b["desired"][k] = obs["desired_goal"]
        else:
            b["obs"][k] = obs
        b["success"][k], b["collision"][k] = info["is_success"], info["collision"]
        b["cost"][k], b["clearance"][k] = info["cost"], info["clearance"]
        self._state[k, vk.DIST] = info["distance_to_goal"]
        terms = info["rewards"]
        for i, key in enumerate(self._reward_keys):
            b["terms"][k, i] = terms[key]
        infos["events"][k] = info["events"]
        rest = {key: v for key, v in info.items() if key not in _BASE_KEYS}
        if rest:
            infos["extra"] = self._add_info(infos["extra"], rest, k)

    # --- batched outputs -------------------------------------------------------------------

    def _new_infos(self) -> dict:
        return {"events": self._no_events.copy(), "extra": {}}

    def _gather(self, rows: np.ndarray) -> tuple:
        """``(obs, rewards, terminated, truncated, (info arrays), masks, any ended)``: fresh
        arrays of the rows' outputs (:func:`~fuzzy_gym.envs.vector_kernels.gather`)."""
        b = self._buf
        (obs, robot, achieved, desired, rewards, terminated, truncated, ok, coll, cost, dist,
         clear, terms, masks, done) = vk.gather(
            b["obs"], b["robot"], b["achieved"], b["desired"], b["rewards"], b["terminated"],
            b["truncated"], b["success"], b["collision"], b["cost"], self._state,
            b["clearance"], b["terms"], len(self._reward_keys), self._autoreset, rows)
        self._any_done = done
        if self._goal_obs:
            obs = {"observation": robot, "achieved_goal": achieved, "desired_goal": desired}
        return obs, rewards, terminated, truncated, (ok, coll, cost, dist, clear), terms, \
            masks, rows, done

    def _infos(self, out: tuple, infos: dict) -> dict[str, Any]:
        """The info of a gathered step or reset, batched as Gymnasium's ``_add_info`` does
        (each key's array and its ``_key`` mask; rows not in it zero or None)."""
        (ok, coll, cost, dist, clear), terms, masks, rows = out[4], out[5], out[6], out[7]
        events = infos["events"]
        if not rows.all():
            events[~rows] = None
        rewards = {}
        for i, key in enumerate(self._reward_keys):
            rewards[key], rewards["_" + key] = terms[i], masks[7 + i]
        info = {"is_success": ok, "_is_success": masks[0], "collision": coll,
                "_collision": masks[1], "cost": cost, "_cost": masks[2],
                "distance_to_goal": dist, "_distance_to_goal": masks[3],
                "clearance": clear, "_clearance": masks[4], "rewards": rewards,
                "_rewards": masks[5], "events": events, "_events": masks[6]}
        info.update(infos["extra"])
        return info


def _row(infos: dict, k: int) -> dict[str, Any]:
    """Sub-env ``k``'s entries of a batched info (the keys its mask marks)."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_") or not infos.get("_" + key, np.zeros(k + 1, bool))[k]:
            continue
        out[key] = _row(value, k) if isinstance(value, dict) else value[k]
        if isinstance(out[key], np.generic):
            out[key] = out[key].item()
    return out


def _drop_row(extra: dict, k: int) -> None:
    """Take row ``k`` out of the batched ``extra`` keys (a key no row has left is dropped)."""
    for key in [key for key in extra if not key.startswith("_")]:
        mask = extra["_" + key]
        mask[k] = False
        if isinstance(extra[key], np.ndarray):
            extra[key][k] = None if extra[key].dtype == object else 0
        if not mask.any():
            del extra[key], extra["_" + key]


def make_vector_env(num_envs: int, **kwargs: Any) -> FuzzyNavVectorEnv:
    """Every FuzzyNav id's ``vector_entry_point`` (``gym.make_vec(ID, num_envs=N,
    vectorization_mode="vector_entry_point")``): a :class:`FuzzyNavVectorEnv`."""
    return FuzzyNavVectorEnv(num_envs, **kwargs)
