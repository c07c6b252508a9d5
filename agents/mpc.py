"""A model-predictive height policy: how far could any height policy walk?

:class:`ModelPredictiveHeights` knows the exact model (the env's own walker parameters
and slope, stepped by :class:`toe_env.analytic.AnalyticWalker`, the same compiled step the
env takes) and, at each heel strike, tries every height of a grid: it rolls the model
ahead ``horizon`` steps with no pushes and keeps the height whose rollout survives the
most steps and, among those, ends nearest its gait's fixed point. It sees what the agents
see (the post-strike state, the stance foot's heights, the slope), but not the pushes to
come. It is not a controller a robot could run in real time on a microcontroller; it
bounds what a height policy can reach under the held-out disturbances (docs/agents.md,
"Headroom").

The rollout of a candidate toe height ``c`` [m], from the post-strike state ``s_k`` with
the stance heights ``h_k`` already set (the action acts one stance later):

1. ``s_{k+1} = step(s_k, h_k)``: the stance under way (the same for every candidate);
2. ``s_{k+2} = step(s_{k+1}, c)``: the foot now in the air lands with ``c``;
3. ``horizon - 2`` more steps with ``c`` on every stance.

Score: (completed steps of the rollout, minus the distance of its last post-strike
state to the period-one gait of ``c`` at the slope), compared lexicographically; the
distance is that of the env's gait tracking (angles in rad, rates in the time unit
``sqrt(l / g)``, the planar components). A candidate whose gait does not exist scores
``-inf`` on the distance (its rollout's survival still counts). When the stance under
way falls whatever the choice, the policy returns the grid's middle height (the step
ends in the fall anyway).

On a slope course the model assumes the current slope for the whole horizon (no
preview of the next segment).

Planar model only (``ToeWalkerPlanar-v0``): its toe is the one height of the action.
The gaits come from :func:`toe_env.analytic.gait.gait_state`, cached per (slope,
height) for the policy's life; every call after the first at a slope is a lookup.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from toe_env.analytic import AnalyticWalker, FootHeights
from toe_env.envs.toe_walker import STATE_NAMES, ToeWalkerEnv

from .policies import (
    FixedHeights,
    PolicyError,
    SlopeScheduledHeights,
    format_height,
    heights_to_action,
)

#: Candidate toe heights [m] of the default grid: fine over the band where the toe helps
#: at shallow slopes (16-30 mm; below about 15 mm the walker falls within two steps),
#: coarser up to the top of the range (0.06 m, out of reach of the usual gaits: "no toe").
DEFAULT_CANDIDATES = (0.016, 0.018, 0.020, 0.022, 0.024, 0.026, 0.028, 0.032, 0.036,
                      0.042, 0.048, 0.054, 0.06)

#: Most steps walked to find the gait a walk settles on (:meth:`ModelPredictiveHeights.settled_cycle`).
SETTLE_STEPS = 2000

#: Steps of the default rollout (the stance under way, the candidate's landing and
#: ``horizon - 2`` more).
DEFAULT_HORIZON = 4


class ModelPredictiveHeights:
    """The model-predictive height policy of the module docstring.

    Args:
        candidates: toe heights [m] tried at each decision (at least one; each within the
            env's toe range, checked at ``reset``).
        horizon: steps of each rollout, at least 2 (the stance under way and the
            candidate's).
        reference: the heights of the rollout's later steps: a
            :class:`~agents.policies.SlopeScheduledHeights` (the bin of the slope) or a
            :class:`~agents.policies.FixedHeights`; None: the candidate's own height.
        name: shown in the reports.

    After ``act``, ``last_scores`` holds each candidate's score of the decision just
    taken (a list in the order of ``candidates``).
    """

    def __init__(self, candidates: Sequence[float] = DEFAULT_CANDIDATES,
                 horizon: int = DEFAULT_HORIZON,
                 reference: SlopeScheduledHeights | FixedHeights | None = None,
                 push_sigmas: Sequence[float] = (), name: str = "MPC"):
        cands = tuple(candidates)
        if not cands:
            raise PolicyError("an MPC policy needs at least one candidate height")
        for c in cands:
            if not (isinstance(c, (int, float)) and math.isfinite(c) and c >= 0):
                raise PolicyError(f"candidate heights must be finite non-negative numbers "
                                  f"of metres, got {c!r}")
        if not (isinstance(horizon, int) and horizon >= 2):
            raise PolicyError(f"horizon must be an integer >= 2 steps, got {horizon!r}")
        if reference is not None and not isinstance(reference, (SlopeScheduledHeights,
                                                                FixedHeights)):
            raise PolicyError(f"reference must be fixed or per-slope heights (or None), "
                              f"got {type(reference).__name__}")
        #: The candidate toe heights [m].
        self.candidates = tuple(float(c) for c in cands)
        #: Steps of each rollout.
        self.horizon = horizon
        #: The later steps' heights (None: each candidate's own).
        self.reference = reference
        #: Pushes of the scenarios besides the unpushed one, in multiples of the env's
        #: ``push_std``, on the stance under way.
        self.push_sigmas = tuple(float(k) for k in push_sigmas if k != 0.0)
        self.name = name
        self._pushes: tuple[float, ...] = (0.0,)
        self._heights = [FootHeights(toe=c, arch=None) for c in self.candidates]
        self._fallback = self.candidates[len(self.candidates) // 2]
        self._env: ToeWalkerEnv | None = None
        self._walker: AnalyticWalker | None = None
        self._gaits: dict[tuple[float, float | None], np.ndarray | None] = {}
        self._offs: dict[float | None, np.ndarray] = {}
        self._actions: list[np.ndarray] = []
        self._weights = np.ones(6)
        self._state_idx: list[tuple[int, slice]] = []
        self._toe_idx = 0
        self._top = 0.0
        self.last_scores: list[tuple[int, int, float]] = []

    def reset(self, env) -> None:
        u = env.unwrapped
        if not isinstance(u, ToeWalkerEnv) or not u.planar:
            raise PolicyError(f"{self.name} runs on the planar analytic walker "
                              f"(ToeWalkerPlanar-v0), not {type(u).__name__}"
                              + ("" if not isinstance(u, ToeWalkerEnv) else " with model='3d'"))
        if u.observation == "sensed":
            raise PolicyError(f"{self.name} reads the walker state from the observation: "
                              "make the env with observation='absolute' or 'deviation'")
        if u.decision != "strike":
            raise PolicyError(f"{self.name} decides at heel strikes: make the env with "
                              f"decision='strike', got {u.decision!r}")
        lo, hi = u.height_ranges()[0]
        for c in self.candidates:
            if not lo <= c <= hi:
                raise PolicyError(f"candidate toe height {format_height(c)} is outside the "
                                  f"env's range {format_height(lo)} to {format_height(hi)}")
        self._top = hi
        if self._walker is None or self._walker.params != u.params:
            self._walker = AnalyticWalker(u.params, u.slope)
            self._gaits.clear()
            self._offs.clear()
        elif self._walker.slope != u.slope:
            self._walker.set_slope(u.slope)
        if self._env is None or self._env.unwrapped is not u:
            self._actions = [heights_to_action(env, c, None) for c in self.candidates]
        self._env = env
        p = u.params
        # the tracking distance's units: rates in the time unit sqrt(l / g)
        self._weights = np.array([1.0, 1.0, 1.0] + [math.sqrt(p.l / p.g)] * 3)
        self._pushes = (0.0,) + tuple(k * u.push_std for k in self.push_sigmas)
        st = u.observation_structure
        self._state_idx = [(i, st[n]) for i, n in enumerate(STATE_NAMES) if n in st]
        self._toe_idx = st["toe_height"].start

    def later_heights(self, slope: float, i: int) -> FootHeights:
        """The heights [m] of the rollout's steps after candidate ``i``'s, at ``slope``
        [rad]: the reference's (a retracted toe is the top of the range) or the
        candidate's."""
        if self.reference is None:
            return self._heights[i]
        fixed = self.reference.pick(slope) if isinstance(self.reference, SlopeScheduledHeights) \
            else self.reference
        return FootHeights(toe=self._top if fixed.toe is None else fixed.toe, arch=None)

    def _offsets(self, heights: FootHeights) -> np.ndarray:
        """The contact offsets of ``heights`` (:meth:`AnalyticWalker.offsets`), cached per toe
        (the rollouts switch heights at every step)."""
        if heights.toe not in self._offs:
            self._offs[heights.toe] = cast(AnalyticWalker, self._walker).offsets(heights)
        return self._offs[heights.toe]

    def settled_cycle(self, slope: float, heights: FootHeights,
                      start: np.ndarray) -> np.ndarray | None:
        """The post-strike states, shape (1, 6) or (2, 6) [rad, rad/s], of the period-one
        or period-two gait that the walk from ``start`` at ``slope`` [rad] with ``heights``
        on every stance settles on (post-strike states two steps apart within 1e-9 in
        at most :data:`SETTLE_STEPS` steps), cached per (slope, toe); None where it falls
        or does not settle (then cached too). Where the toe helps at shallow slopes the
        gait is a period-two one (docs/agents.md, "Headroom")."""
        key = (slope, heights.toe)
        if key not in self._gaits:
            walker = cast(AnalyticWalker, self._walker)
            found = None
            seen = [start]
            for _ in range(SETTLE_STEPS):
                res = walker.step(seen[-1], heights)
                if res.fell:
                    break
                seen.append(res.state)
                if len(seen) >= 3 and float(np.max(np.abs(seen[-1] - seen[-3]))) < 1e-9:
                    one = float(np.max(np.abs(seen[-1] - seen[-2]))) < 1e-9
                    found = np.array(seen[-1:] if one else seen[-2:])
                    break
            self._gaits[key] = found
        return self._gaits[key]

    def scores(self, state: np.ndarray, stance: FootHeights) -> list[tuple[int, int, float]]:
        """Each candidate's score from the post-strike ``state`` (6,) [rad, rad/s] with
        ``stance`` on the stance foot, on the walker's current slope: (push scenarios
        whose rollout completes the horizon, completed steps over all scenarios,
        -distance of the unpushed rollout's last state to the later heights' gait)."""
        from toe_env.analytic.dynamics import apply_hip_push

        walker = cast(AnalyticWalker, self._walker)
        slope = walker.slope
        firsts = []
        for dv in self._pushes:
            y0 = state if dv == 0.0 else apply_hip_push(state, walker.par, dv, 0.0)
            firsts.append(walker.step(y0, stance))
        out = []
        for i, h in enumerate(self._heights):
            later = self.later_heights(slope, i)
            off, later_off = self._offsets(h), self._offsets(later)
            whole = total = 0
            dist = -math.inf
            for j, first in enumerate(firsts):
                if first.fell:
                    continue
                y = first.state
                done = 1
                for k in range(self.horizon - 1):
                    res = walker.step(y, h, offsets=off) if k == 0 else \
                        walker.step(y, later, offsets=later_off)
                    if res.fell:
                        break
                    y = res.state
                    done += 1
                total += done
                if done == self.horizon:
                    whole += 1
                    if j == 0:
                        cycle = self.settled_cycle(slope, later, y)
                        if cycle is not None:
                            dist = -float(np.min(np.linalg.norm((cycle - y) * self._weights,
                                                                axis=1)))
            out.append((whole, total, dist))
        return out

    def act(self, obs, info) -> np.ndarray:
        if self._env is None or self._walker is None:
            raise RuntimeError("call reset(env) before act()")
        u = cast(ToeWalkerEnv, self._env.unwrapped)
        if self._walker.slope != u.slope:  # (a slope course moved on)
            self._walker.set_slope(u.slope)
        o = u.physical_observation(obs)
        state = np.zeros(6)
        for i, sl in self._state_idx:
            state[i] = o[sl][0]
        stance = FootHeights(toe=float(o[self._toe_idx]), arch=None)
        self.last_scores = self.scores(state, stance)
        # (ties go to the candidate nearest the later steps' height)
        ref = self.later_heights(u.slope, 0).toe if self.reference is not None else None
        best = max(range(len(self.candidates)),
                   key=lambda i: (self.last_scores[i],
                                  0.0 if ref is None else -abs(self.candidates[i] - ref)))
        if self.last_scores[best][1] == 0:  # the stance under way falls whatever the choice
            return heights_to_action(self._env, self._fallback, None)
        return self._actions[best].copy()

    def env_kwargs(self, env_id: str) -> dict:
        return {}

    def as_dict(self) -> dict:
        return {"kind": "mpc", "name": self.name, "candidates": list(self.candidates),
                "horizon": self.horizon,
                "reference": None if self.reference is None else self.reference.as_dict()}
