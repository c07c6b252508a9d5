"""A model-predictive height policy: how far could a height policy walk?

:class:`ModelPredictiveHeights` knows the exact model (the env's own walker parameters
and slope, stepped by :class:`toe_env.analytic.AnalyticWalker`, the same compiled step the
env takes) and, at each heel strike, tries every toe height of a grid (and the
reference's own): it rolls the model ahead ``horizon`` steps and keeps the toe whose
rollouts survive best and, among equals, end nearest the gait the reference settles on.
It sees what the agents see (the post-strike state, the stance foot's heights, the
slope), but not the pushes to come. It is a probe of the task's headroom, not a
controller for a robot (docs/agents.md, "Headroom").

The rollout of a candidate toe height ``c`` [m], from the post-strike state ``s_k`` with
the stance heights ``h_k`` already set (the action acts one stance later):

1. ``s_{k+1} = step(push(s_k), h_k)``: the stance under way, the same for every
   candidate; ``push`` is none (the unpushed rollout) or one of the push scenarios
   (``push_sigmas``: a forward hip push of that many times the env's ``push_std``, as the
   env applies it at the heel strike, :func:`toe_env.analytic.dynamics.apply_hip_push`);
2. ``s_{k+2} = step(s_{k+1}, c)``: the foot now in the air lands with ``c``;
3. ``horizon - 2`` more steps at the later heights: the reference's at the slope
   (``reference``, e.g. the per-slope hand-tuned heights), or ``c`` without one.

Score, compared lexicographically: (rollouts that complete the horizon, completed steps
over all rollouts, minus the distance of the unpushed rollout's last post-strike state
to the gait that the later heights settle on). The distance is that of the env's gait
tracking (angles in rad, rates in the time unit ``sqrt(l / g)``); the gait is the
period-one or period-two cycle the walk at the later heights settles on
(:meth:`ModelPredictiveHeights.settled_cycle`: where the toe helps at shallow slopes
the hand-tuned toe's gait alternates, period two), ``-inf`` where it falls or does not
settle. Ties go to the candidate nearest the reference's toe. When every rollout falls
in the stance under way, the reference's toe (or the grid's middle one) is returned: the
step ends in the fall whatever the choice.

On a slope course the model assumes the current slope for the whole horizon (no preview
of the next segment). Planar model only (``ToeWalkerPlanar-v1``): its toe is the one
height of the action.

Cost: ``(1 + len(push_sigmas)) * (1 + n_candidates * (horizon - 1))`` analytic steps per
decision (40 with the defaults), plus the settling walks, once per (slope, later toe).

:class:`RolloutHeights` is its sibling at mid-stance: the same model and grid, each
candidate scored by its expected stances survived under the env's own push law
(docs/agents.md, "A rollout planner at mid-stance").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist
from typing import cast

import numpy as np

from toe_env.analytic import AnalyticWalker, FootHeights
from toe_env.analytic.dynamics import apply_hip_push
from toe_env.envs.analytic_plant import AnalyticPlant

from .base import PolicyError, format_height, heights_to_action, interface_of, plant_of
from .fixed import FixedHeights, SlopeScheduledHeights

#: Candidate toe heights [m] of the default grid: fine over the band where the toe helps
#: at shallow slopes (where that band lies and what lower toes do: docs/agents.md,
#: "Headroom on the planar default"), coarser up to the top of the range (0.06 m, out of
#: reach of the usual gaits: "no toe").
DEFAULT_CANDIDATES = (0.016, 0.018, 0.020, 0.022, 0.024, 0.026, 0.028, 0.032, 0.036,
                      0.042, 0.048, 0.054, 0.06)

#: Steps of the default rollout (the stance under way, the candidate's and two more).
DEFAULT_HORIZON = 4

#: Most steps walked to find the gait a walk settles on
#: (:meth:`ModelPredictiveHeights.settled_cycle`).
SETTLE_STEPS = 2000

#: Score of a decision: (rollouts completing the horizon, completed steps, -distance).
Score = tuple[int, int, float]


class ModelPredictiveHeights:
    """The model-predictive height policy of the module docstring.

    Args:
        candidates: toe heights [m] tried at each decision (at least one; each within the
            env's toe range, checked at ``reset``), besides the reference's toe.
        horizon: steps of each rollout, at least 2 (the stance under way and the
            candidate's).
        reference: the heights of the rollout's later steps: a
            :class:`~agents.policies.SlopeScheduledHeights` (its bin of the slope) or a
            :class:`~agents.policies.FixedHeights`; None: each candidate's own toe.
        push_sigmas: the push scenarios besides the unpushed rollout, each a forward hip
            push on the stance under way of that many times the env's ``push_std``
            (negative: backward); default none (no pushes foreseen).
        name: shown in the reports.

    After ``act``, ``last_candidates`` and ``last_scores`` hold the toes [m] tried at
    the decision just taken and their scores, in the same order.
    """

    #: The decision point this policy acts at (the plant's ``decision``).
    decision = "strike"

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
        for k in push_sigmas:
            if not (isinstance(k, (int, float)) and math.isfinite(k) and k != 0):
                raise PolicyError(f"push_sigmas must be finite non-zero multiples of the "
                                  f"env's push_std, got {k!r}")
        #: The candidate toe heights [m] of the grid.
        self.candidates = tuple(float(c) for c in cands)
        #: Steps of each rollout.
        self.horizon = horizon
        #: The later steps' heights (None: each candidate's own).
        self.reference = reference
        #: Push scenarios on the stance under way, in multiples of the env's push_std.
        self.push_sigmas = tuple(float(k) for k in push_sigmas)
        self.name = name
        self._env = None  # set by reset(env)
        self._plant: AnalyticPlant | None = None
        self._walker: AnalyticWalker | None = None
        self._cycles: dict[tuple[float, float], np.ndarray | None] = {}
        self._offs: dict[float, np.ndarray] = {}
        self._pushes: tuple[float, ...] = (0.0,)
        self._weights = np.ones(6)
        self._top = 0.0
        self.last_candidates: tuple[float, ...] = ()
        self.last_scores: list[Score] = []

    def reset(self, env) -> None:
        """Reads the model through the env's plant (its observations are decoded by the
        env's interface, whatever their form); a :class:`PolicyError` unless the plant is
        the planar analytic walker deciding at :attr:`decision`."""
        plant = plant_of(env)
        interface = interface_of(env)
        if not isinstance(plant, AnalyticPlant) or not plant.planar:
            raise PolicyError(f"{self.name} runs on the planar analytic walker "
                              f"(ToeWalkerPlanar-v1), not {type(plant).__name__}"
                              + ("" if not isinstance(plant, AnalyticPlant)
                                 else " with model='3d'"))
        if plant.decision != self.decision:
            where = "heel strikes" if self.decision == "strike" else "mid-stance"
            raise PolicyError(f"{self.name} decides at {where} (decision="
                              f"{self.decision!r}); the env decides at {plant.decision!r}")
        lo, hi = interface.height_ranges()[0]
        for c in self.candidates:
            if not lo <= c <= hi:
                raise PolicyError(f"candidate toe height {format_height(c)} is outside the "
                                  f"env's range {format_height(lo)} to {format_height(hi)}")
        self._top = hi
        if self._walker is None or self._walker.params != plant.params:
            self._walker = AnalyticWalker(plant.params, plant.slope)
            self._cycles.clear()
            self._offs.clear()
        elif self._walker.slope != plant.slope:
            self._walker.set_slope(plant.slope)
        self._env, self._plant = env, plant
        p = plant.params
        # the tracking distance's units: rates in the time unit sqrt(l / g)
        self._weights = np.array([1.0, 1.0, 1.0] + [math.sqrt(p.l / p.g)] * 3)
        self._pushes = (0.0,) + tuple(k * plant.push_std for k in self.push_sigmas)

    def reference_toe(self, slope: float) -> float | None:
        """The reference's toe [m] at ``slope`` [rad] (a retracted one is the top of the
        range), None without a reference."""
        if self.reference is None:
            return None
        fixed = self.reference.pick(slope) if isinstance(self.reference, SlopeScheduledHeights) \
            else self.reference
        return self._top if fixed.toe is None else float(fixed.toe)

    def candidates_at(self, slope: float) -> tuple[float, ...]:
        """The toes [m] tried at ``slope`` [rad]: the grid and the reference's toe."""
        ref = self.reference_toe(slope)
        return self.candidates if ref is None or ref in self.candidates \
            else self.candidates + (ref,)

    def _offsets(self, toe: float) -> np.ndarray:
        """The contact offsets of ``toe`` [m] (:meth:`AnalyticWalker.offsets`), cached: the
        rollouts switch heights from step to step."""
        if toe not in self._offs:
            walker = cast(AnalyticWalker, self._walker)
            self._offs[toe] = walker.offsets(FootHeights(toe=toe, arch=None))
        return self._offs[toe]

    def _step(self, y: np.ndarray, toe: float):
        return cast(AnalyticWalker, self._walker).step(y, FootHeights(toe=toe, arch=None),
                                                       offsets=self._offsets(toe))

    def settled_cycle(self, slope: float, toe: float, start: np.ndarray) -> np.ndarray | None:
        """The post-strike states, shape (1, 6) or (2, 6) [rad, rad/s], of the period-one
        or period-two gait that the walk from ``start`` at the walker's slope ``slope``
        [rad] with ``toe`` [m] on every stance settles on (post-strike states two steps
        apart within 1e-9 in at most :data:`SETTLE_STEPS` steps); None where it falls or
        does not settle. Cached per (slope, toe), failures too."""
        key = (slope, toe)
        if key not in self._cycles:
            found = None
            seen = [start]
            for _ in range(SETTLE_STEPS):
                res = self._step(seen[-1], toe)
                if res.fell:
                    break
                seen.append(res.state)
                if len(seen) >= 3 and float(np.max(np.abs(seen[-1] - seen[-3]))) < 1e-9:
                    one = float(np.max(np.abs(seen[-1] - seen[-2]))) < 1e-9
                    found = np.array(seen[-1:] if one else seen[-2:])
                    break
            self._cycles[key] = found
        return self._cycles[key]

    def walk(self, y: np.ndarray, first_toe: float, later_toe: float,
             n: int) -> tuple[int, np.ndarray]:
        """Up to ``n`` stances from the post-strike state ``y`` [rad, rad/s], the first on
        ``first_toe`` [m], the others on ``later_toe``, stopping at a fall: (stances
        completed, the last post-strike state reached)."""
        done = 0
        for k in range(n):
            res = self._step(y, first_toe if k == 0 else later_toe)
            if res.fell:
                break
            y, done = res.state, done + 1
        return done, y

    def _observed(self, obs) -> tuple[float, np.ndarray, float]:
        """At a decision: the slope [rad], the walker state (6,) [rad, rad/s] and the
        stance toe [m] the observation shows (decoded by the env's interface), the
        model's slope moved on with the plant's (a slope course)."""
        if self._env is None or self._walker is None or self._plant is None:
            raise RuntimeError("call reset(env) before act()")
        slope = self._plant.slope
        if self._walker.slope != slope:  # (a slope course moved on)
            self._walker.set_slope(slope)
        state, stance, _ = interface_of(self._env).decode(obs)
        return slope, state, self._top if stance.toe is None else float(stance.toe)

    @staticmethod
    def _best(cands: Sequence[float], scores: Sequence, ref: float | None) -> float:
        """The candidate of the best score; ties to the one nearest ``ref``."""
        best = max(range(len(cands)), key=lambda i: (
            scores[i], 0.0 if ref is None else -abs(cands[i] - ref)))
        return cands[best]

    def scores(self, state: np.ndarray, stance_toe: float,
               candidates: Sequence[float]) -> list[Score]:
        """Each candidate toe's score (module docstring) from the post-strike ``state``
        (6,) [rad, rad/s] with ``stance_toe`` [m] on the stance foot, on the walker's
        current slope."""

        walker = cast(AnalyticWalker, self._walker)
        slope = walker.slope
        ref = self.reference_toe(slope)
        firsts = [self._step(state if dv == 0.0 else
                             apply_hip_push(state, walker.par, dv, 0.0), stance_toe)
                  for dv in self._pushes]
        out = []
        for c in candidates:
            later = c if ref is None else ref
            whole = total = 0
            dist = -math.inf
            for j, first in enumerate(firsts):
                if first.fell:
                    continue
                more, y = self.walk(first.state, c, later, self.horizon - 1)
                done = 1 + more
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
        slope, state, stance_toe = self._observed(obs)
        cands = self.candidates_at(slope)
        scores = self.scores(state, stance_toe, cands)
        self.last_candidates, self.last_scores = cands, scores
        ref = self.reference_toe(slope)
        if max(s[1] for s in scores) == 0:  # the stance under way falls whatever the choice
            toe = ref if ref is not None else self.candidates[len(self.candidates) // 2]
        else:
            toe = self._best(cands, scores, ref)
        return heights_to_action(self._env, toe, None)

    def as_dict(self) -> dict:
        return {"kind": "mpc", "name": self.name, "candidates": list(self.candidates),
                "horizon": self.horizon, "push_sigmas": list(self.push_sigmas),
                "reference": None if self.reference is None else self.reference.as_dict()}


#: Pushed scenarios per decision of :class:`RolloutHeights` by default (docs/agents.md,
#: "A rollout planner at mid-stance": chosen on the tuning set).
DEFAULT_ROLLOUT_PUSHES = 4

#: Stances of each rollout of :class:`RolloutHeights` by default: the candidate's (the
#: pushed one) and nine at the base heights (chosen on the tuning set with
#: :data:`DEFAULT_ROLLOUT_PUSHES`).
DEFAULT_ROLLOUT_HORIZON = 10


class RolloutHeights(ModelPredictiveHeights):
    """A Monte-Carlo rollout planner at mid-stance: one step of policy improvement on the
    reference heights (the base policy), scored by what the evaluation scores, steps
    survived under the env's pushes.

    At the mid-stance of stance ``k`` (the env's ``decision="mid_stance"``) the rest of
    that stance is deterministic: the planner finishes it from the observed mid-stance
    state with the stance toe ``h_k`` (the heel carrying the walker, as on the planar
    gaits at mid-stance) to the post-strike state ``s``. The action sets the toe ``c`` of
    stance ``k + 1``, the one that starts with the env's push, if one comes (probability
    ``push_prob``, a forward hip push of N(0, ``push_std``) m/s just after the strike:
    :func:`toe_env.analytic.dynamics.apply_hip_push`, as the env applies it). For each
    candidate ``c`` the planner walks ``horizon`` stances from ``s``: stance ``k + 1`` on
    ``c``, the later ones on the reference's toe at the slope (``c`` without a
    reference), in ``1 + n_pushes`` scenarios: no push, and a push of each of
    ``n_pushes`` sizes ``dv_j`` drawn from N(0, ``push_std``) at the start of stance
    ``k + 1``, stratified (one in each of ``n_pushes`` equal-probability slices of the
    law: an unbiased estimate with no more variance than as many independent draws; the
    outcome is a step function of the push, stepping at the walker's push margins). The
    score is the expected number of stances completed,

        ``(1 - push_prob) * S_0(c) + push_prob * mean_j S_j(c)``,

    the push law stratified on whether the next push comes (no later pushes are
    foreseen: the planner answers those at the next mid-stance). The same ``dv_j`` serve
    every candidate (common random numbers), drawn by a Generator seeded by ``seed`` and
    the observation's bits, so a decision depends on the observation alone and an
    evaluation is the same however its episodes are ordered or sharded. The best score
    wins; ties go to the candidate nearest the reference's toe. When the stance under
    way falls whatever the choice, the reference's toe (or the grid's middle one).

    Cost: ``1 + n_candidates * (1 + n_pushes) * horizon`` analytic steps per decision at
    most (rollouts stop at a fall). On a slope course the model assumes the current slope
    for the whole horizon. Planar model only, like :class:`ModelPredictiveHeights`.

    Args:
        candidates, reference, name: as :class:`ModelPredictiveHeights`.
        n_pushes: pushed scenarios per decision, an integer >= 1.
        horizon: stances of each rollout from the strike, an integer >= 1 (1: the
            candidate's stance only).
        seed: seeds the pushes' Generator, an integer >= 0.

    After ``act``, ``last_candidates`` and ``last_expected`` hold the toes [m] tried and
    their expected stances completed, in the same order; ``last_pushes`` the push sizes
    [m/s] of the decision (empty when the stance under way falls).
    """

    decision = "mid_stance"

    def __init__(self, candidates: Sequence[float] = DEFAULT_CANDIDATES,
                 n_pushes: int = DEFAULT_ROLLOUT_PUSHES,
                 horizon: int = DEFAULT_ROLLOUT_HORIZON,
                 reference: SlopeScheduledHeights | FixedHeights | None = None,
                 seed: int = 0, name: str = "rollout planner"):
        if not (isinstance(n_pushes, int) and not isinstance(n_pushes, bool) and n_pushes >= 1):
            raise PolicyError(f"n_pushes must be an integer >= 1 scenarios, got {n_pushes!r}")
        if not (isinstance(horizon, int) and not isinstance(horizon, bool) and horizon >= 1):
            raise PolicyError(f"horizon must be an integer >= 1 stances, got {horizon!r}")
        if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
            raise PolicyError(f"seed must be an integer >= 0, got {seed!r}")
        super().__init__(candidates, max(horizon, 2), reference, (), name)
        #: Stances of each rollout from the strike.
        self.horizon = horizon
        #: Pushed scenarios per decision.
        self.n_pushes = n_pushes
        #: Seed of the pushes' Generator.
        self.seed = seed
        self._push_prob = 0.0
        self._push_std = 0.0
        self.last_expected: list[float] = []
        self.last_pushes = np.zeros(0)

    def reset(self, env) -> None:
        super().reset(env)
        plant = plant_of(env)
        self._push_prob, self._push_std = float(plant.push_prob), float(plant.push_std)

    def pushes(self, obs) -> np.ndarray:
        """The ``n_pushes`` forward push sizes [m/s] of the decision at ``obs``: N(0,
        ``push_std``), stratified (one draw in each of ``n_pushes`` equal-probability
        slices of the law, in order), from a Generator seeded by ``seed`` and the
        observation's bits."""
        bits = np.frombuffer(np.ascontiguousarray(obs, dtype=np.float32).tobytes(),
                             dtype=np.uint32)
        rng = np.random.default_rng([self.seed, *bits.tolist()])
        u = (np.arange(self.n_pushes) + rng.random(self.n_pushes)) / self.n_pushes
        inv = NormalDist(0.0, self._push_std).inv_cdf if self._push_std > 0.0 else None
        return np.array([0.0 if inv is None else inv(min(max(x, 1e-12), 1 - 1e-12))
                         for x in u])

    def expected_stances(self, strike_state: np.ndarray, candidates: Sequence[float],
                         pushes: np.ndarray) -> list[float]:
        """Each candidate toe's score (class docstring) from the post-strike state
        ``strike_state`` (6,) [rad, rad/s] that starts its stance, with the push sizes
        ``pushes`` [m/s], on the walker's current slope."""
        walker = cast(AnalyticWalker, self._walker)
        ref = self.reference_toe(walker.slope)
        starts = [strike_state]
        for dv in pushes:
            y = apply_hip_push(strike_state, walker.par, float(dv), 0.0)
            starts.append(y if np.isfinite(y).all() else strike_state)
        p = self._push_prob if len(pushes) and self._push_std > 0.0 else 0.0
        weights = [1.0 - p] + [p / len(pushes)] * len(pushes)
        out = []
        for c in candidates:
            later = c if ref is None else ref
            score = 0.0
            for w, y in zip(weights, starts, strict=True):
                if w == 0.0:
                    continue
                score += w * self.walk(y, c, later, self.horizon)[0]
            out.append(score)
        return out

    def act(self, obs, info) -> np.ndarray:
        slope, state, stance_toe = self._observed(obs)
        ref = self.reference_toe(slope)
        fallback = ref if ref is not None else self.candidates[len(self.candidates) // 2]
        # the rest of the stance under way (from its post-strike state if it has no
        # mid-stance, info["at_mid_stance"] False: the same heel-pivot step)
        finish = self._step(state, stance_toe)
        cands = self.candidates_at(slope)
        self.last_candidates = cands
        if finish.fell:  # the stance under way falls whatever the choice
            self.last_expected, self.last_pushes = [], np.zeros(0)
            return heights_to_action(self._env, fallback, None)
        self.last_pushes = self.pushes(obs)
        scores = self.expected_stances(finish.state, cands, self.last_pushes)
        self.last_expected = scores
        return heights_to_action(self._env, self._best(cands, scores, ref), None)

    def as_dict(self) -> dict:
        return {"kind": "rollout", "name": self.name, "candidates": list(self.candidates),
                "n_pushes": self.n_pushes, "horizon": self.horizon, "seed": self.seed,
                "reference": None if self.reference is None else self.reference.as_dict()}
