"""Stripped-down envs for ``bench_env.py`` only: how little an env step can cost.

Neither is part of the package or fit for training: they drop every option of
:class:`~toe_env.envs.toe_walker.ToeWalkerEnv` (pushes, mid-stance decisions, reward
choices, retracted pins, rendering, the arch) and fill ``info`` with constants where the
real env computes. Both run the planar gait of ``bench_env.py``'s ``planar-gait`` scenario
(the benchmark checks that their observations match the real env's first).

- :class:`FloorEnv`: the real env's physics call (``Walker.step``), action check and
  observation, and the fewest Python lines around them.
- :class:`CoreEnv`: the contact offsets, the compiled step map and the observation in one
  numba call (no ``Walker.step``); the Python left is the action check, the info dict and
  Gymnasium's wrappers.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numba as nb
import numpy as np

from toe_env.analytic import dynamics as dyn
from toe_env.analytic.integrator import EV_ROW, O_EV, O_Y, OUT_SIZE, walk_step
from toe_env.analytic.simulator import FALL_REASONS, _contact_names
from toe_env.envs.toe_walker import ToeWalkerEnv

FLOOR_ID = "bench/ToeWalkerFloor-v0"
CORE_ID = "bench/ToeWalkerCore-v0"


class FloorEnv(ToeWalkerEnv):
    """ToeWalkerPlanar-v0 with everything optional stripped from ``step`` (benchmark only:
    no pushes, no mid-stance decision, no reward options, no retracted pins, no render,
    constant info entries). Same physics calls, action check and observation."""

    def step(self, action):
        if self._fallen:
            raise RuntimeError("call reset() first")
        new_heights = self._heights_from_action(action)  # the real env's action check
        res = self._walker.step(self._state, self._heights)
        state = res.state.tolist()
        fell = res.fell
        if not fell and math.isfinite(sum(state)):
            self._state = res.state
            self._heights = new_heights
        else:
            self._fallen = fell = True
        speed = res.step_length / res.duration if res.duration > 0.0 else 0.0
        info = {"step_time": res.duration, "step_length": res.step_length, "speed": speed,
                "energy_lost": res.energy_lost, "contacts": res.contacts,
                "toe_height": self._heights.toe, "arch_height": None,
                "n_nonlift": res.n_nonlift, "slope": self._slope,
                "fall_reason": res.fall_reason, "push": (0.0, 0.0), "target_gait": False,
                "reward_alive": 0.0 if fell else 1.0, "reward_fall": 0.0}
        return self._obs(state), info["reward_alive"], fell, False, info


# Layout of CoreEnv's configuration array.
_C_RTOL, _C_ATOL, _C_LFX, _C_SLOPE, _C_N = 0, 1, 2, 3, 4
_C_PICK, _C_LO, _C_HI = 5, 11, 17
_C_SIZE = 23


@nb.njit(cache=True, nogil=True)
def _core_step(y0, cfg, par, out, obs, toe, toe_obs):
    """Offsets of a toe of height ``toe`` (NaN: retracted), one walking step into ``out``,
    and the observation (state clipped, then ``toe_obs`` and the slope) into ``obs``."""
    off = np.full((3, 3), np.nan)
    off[0, :] = 0.0
    if not math.isnan(toe):
        off[1, 0] = math.sqrt(cfg[_C_LFX] ** 2 - toe ** 2)
        off[1, 1] = 0.0
        off[1, 2] = toe
    code = walk_step(y0, par, off, cfg[_C_RTOL], cfg[_C_ATOL], np.empty(0), np.empty((0, 6)),
                     np.zeros(1, dtype=np.int64), np.empty((0, 3)), np.empty((0, 3)),
                     np.zeros(3), out)
    n = int(cfg[_C_N])
    for i in range(n):
        x = out[O_Y + int(cfg[_C_PICK + i])]
        lo, hi = cfg[_C_LO + i], cfg[_C_HI + i]
        obs[i] = lo if x < lo else (hi if x > hi else x)
    obs[n] = toe_obs
    obs[n + 1] = cfg[_C_SLOPE]
    return code


class CoreEnv(ToeWalkerEnv):
    """ToeWalkerPlanar-v0's step as one compiled call plus the least Python (benchmark
    only; see the module docstring)."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        n = len(self._idx)
        cfg = np.zeros(_C_SIZE)
        cfg[_C_RTOL], cfg[_C_ATOL] = self._walker.rtol, self._walker.atol
        cfg[_C_LFX], cfg[_C_SLOPE], cfg[_C_N] = self.params.l_fx, self._slope, n
        cfg[_C_PICK:_C_PICK + n] = self._idx
        cfg[_C_LO:_C_LO + n] = [lo for lo, _ in self._obs_state_bounds]
        cfg[_C_HI:_C_HI + n] = [hi for _, hi in self._obs_state_bounds]
        self._cfg = cfg
        return obs, info

    def step(self, action):
        if self._fallen:
            raise RuntimeError("call reset() first")
        new_heights = self._heights_from_action(action)  # the real env's action check
        stance = self._heights.toe
        out = np.empty(OUT_SIZE)
        obs = np.empty(self.observation_space.shape, np.float32)
        code = _core_step(self._state, self._cfg, self._walker.par, out, obs,
                          math.nan if stance is None else stance, new_heights.toe)
        _, n_ev, duration, lost, n_nonlift, _, *state, step_length = out[:O_Y + 7].tolist()
        fell = code != dyn.G_HEEL
        if fell or not math.isfinite(sum(state)):
            fell = self._fallen = True
            obs = self._obs(self._state.tolist())  # the heights stay those of the stance
        else:
            self._state = out[O_Y:O_Y + 6]
            self._heights = new_heights
        n_ev = int(n_ev)
        contacts = () if n_ev <= 1 else _contact_names(
            tuple(out[O_EV:O_EV + (n_ev - 1) * EV_ROW:EV_ROW].tolist()))
        speed = step_length / duration if duration > 0.0 else 0.0
        info = {"step_time": duration, "step_length": step_length, "speed": speed,
                "energy_lost": lost * self.params.m_h, "contacts": contacts,
                "toe_height": self._heights.toe, "arch_height": None,
                "n_nonlift": int(n_nonlift), "slope": self._slope,
                "fall_reason": FALL_REASONS.get(code) if fell else None, "push": (0.0, 0.0),
                "target_gait": False, "reward_alive": 0.0 if fell else 1.0, "reward_fall": 0.0}
        return obs, info["reward_alive"], fell, False, info


for _id, _cls in ((FLOOR_ID, FloorEnv), (CORE_ID, CoreEnv)):
    gym.register(_id, entry_point=_cls, max_episode_steps=100,
                 kwargs={"model": "planar", "use_arch": False})


def check_against(env_id: str, reference_id: str = "ToeWalkerPlanar-v0", steps: int = 20):
    """Raise unless ``env_id`` gives the reference env's observations on the planar gait."""
    a, b = gym.make(env_id), gym.make(reference_id)
    a.reset(seed=0, options={"slope": 0.009})
    b.reset(seed=0, options={"slope": 0.009})
    action = np.ones(1, np.float32)
    for i in range(steps):
        oa, ob = a.step(action)[0], b.step(action)[0]
        if not np.array_equal(oa, ob):
            raise AssertionError(f"{env_id} step {i}: observation {oa} != {ob}")
    a.close()
    b.close()
