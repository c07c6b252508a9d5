"""The benchmark tasks: one :class:`TaskSpec` per registered id, in one place.

``gym.make(id)`` with no keyword arguments is the task that every report scores: the
spec holds the plant's settings (which walker, which slopes, where it starts), the
interface (action form, observation form, decision point), the disturbances the
held-out and tuning episodes face, the step limit, the seed ranges of the held-out and
tuning sets, and the slope bins. ``toe_env/__init__.py`` registers every spec of
:data:`TASKS`; the agents layer (``agents/conditions.py``, ``toe-walker compare``, the
hyperparameter YAMLs) reads the id's own settings from here and passes no others.

A task that needs other settings is another id, and a change that might change learning
results bumps the version (Gymnasium's rule): each spec keeps its ``version_history``.
``-v0`` is not registered any more: ``gym.make("toe_env:ToeWalker-v0")`` gets
Gymnasium's own ``DeprecatedEnv`` error naming ``-v1``. Each ``-v0`` task is
``gym.make(v1_id, **spec.v0_kwargs)`` (the reports that scored ``-v0`` say so).

This module imports nothing heavy (no Gymnasium envs, no physics), so registration stays
cheap.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

ANALYTIC_ENTRY = "toe_env.envs.toe_walker:ToeWalkerEnv"
BULLET_ENTRY = "toe_env.envs.treadmill_walker:TreadmillWalkerEnv"

#: Seeds of the held-out set start here (``agents/conditions.py``): ``base + 1000 * bin + i``.
HELDOUT_SEED_BASE = 1_000_000
#: Seeds of the tuning set start here (its validation part half a range further).
TUNING_SEED_BASE = 2_000_000
#: Width of each seed range: nothing else (training seeds included) falls inside.
SEED_RANGE = 100_000


def _frozen(d: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class TaskSpec:
    """One registered task.

    ``plant``, ``interface`` and ``disturbances`` are constructor keyword arguments of
    the env at ``entry_point``, grouped by what they set; :attr:`kwargs` joins them and is
    what the id is registered with. ``decision`` is where the action is taken
    (``"strike"``: at the heel strike; ``"mid_stance"``: at mid-stance of the stance
    before the foot lands), the same for every policy of the id's ladder, and
    ``decision_why`` says why it was chosen. ``slope_bins``: the held-out and tuning
    sets' number of equal slope bins across the id's slope range (1 where the slope is
    fixed). ``v0_kwargs``: the keyword arguments that turn this id into what its
    ``-v0`` was (None: it had no ``-v0``). ``course_id``: the id of this task's
    slope-course variant, if it has one (``toe-walker evaluate --course`` and ``compare
    --course`` score it). ``settings_why``: why settings beyond the shared ones are what
    they are, each with its unit (the spec page lists them).
    """

    id: str
    entry_point: str
    max_episode_steps: int
    summary: str
    plant: Mapping[str, Any]
    interface: Mapping[str, Any]
    disturbances: Mapping[str, Any]
    decision: str
    decision_why: str
    version_history: tuple[str, ...]
    v0_kwargs: Mapping[str, Any] | None = None
    slope_bins: int = 5
    course_id: str | None = None
    heldout_seed_base: int = HELDOUT_SEED_BASE
    tuning_seed_base: int = TUNING_SEED_BASE
    settings_why: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("plant", "interface", "disturbances"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.v0_kwargs is not None:
            object.__setattr__(self, "v0_kwargs", _frozen(self.v0_kwargs))
        overlap = (set(self.plant) & set(self.interface)) | (
            set(self.plant) & set(self.disturbances)) | (
            set(self.interface) & set(self.disturbances))
        if overlap:
            raise ValueError(f"{self.id}: keyword arguments set twice: {sorted(overlap)}")
        if self.decision not in ("strike", "mid_stance"):
            raise ValueError(f"{self.id}: decision must be 'strike' or 'mid_stance', got "
                             f"{self.decision!r}")
        if "decision" in self.interface and self.interface["decision"] != self.decision:
            raise ValueError(f"{self.id}: interface decision {self.interface['decision']!r} "
                             f"is not the task's {self.decision!r}")

    @property
    def kwargs(self) -> dict[str, Any]:
        """The env constructor's keyword arguments of this id (a fresh dict)."""
        return {**self.plant, **self.interface, **self.disturbances}

    @property
    def name(self) -> str:
        """The id without its version (``"ToeWalker"`` for ``"ToeWalker-v1"``)."""
        return self.id.rsplit("-v", 1)[0]

    @property
    def version(self) -> int:
        return int(self.id.rsplit("-v", 1)[1])

    @property
    def analytic(self) -> bool:
        return self.entry_point == ANALYTIC_ENTRY


_3D_PLANT = {"model": "3d", "initial_state": "gait"}
_3D_INTERFACE = {"action_mode": "relative", "observation": "deviation", "decision": "mid_stance"}
_3D_DISTURBANCES = {"init_noise": 0.001, "push_prob": 0.05, "push_std": 0.002}
_3D_WHY = ("mid-stance: the heights then act half a step sooner; the LQR deciding there "
           "walks several times as far as at the heel strike, and PPO deciding there comes "
           "close to it (docs/compare/ToeWalker-v0-long, docs/compare/ToeWalker-v1-quick, "
           "docs/journal/2026-12-16-3d-agents.md)")
_3D_V0 = {"decision": "strike"}
_3D_HISTORY = (
    "v1: one decision point for every policy, mid-stance (in v0 each algorithm's YAML "
    "chose its own: PPO at the heel strike, ARS at mid-stance); the registered kwargs are "
    "the scored task. The quick reports on v0 and on v1, and why their figures differ, "
    "rung by rung: docs/journal/2026-12-22-v1-quick-reports.md.",
    "v0: start on the 3D toe gait with init_noise 1e-3 and rare pushes (push_prob 0.05, "
    "push_std 0.002 m/s), relative action, deviation observation, 1,000-step limit, "
    "decision at the heel strike by default.",
)

_PLANAR_PLANT = {"model": "planar", "use_arch": False}
_PLANAR_INTERFACE = {"decision": "mid_stance"}
_PLANAR_DISTURBANCES = {"init_noise": 0.005, "push_prob": 0.1, "push_std": 0.02}
_PLANAR_WHY = ("mid-stance: the heights then act half a step sooner; PPO, the LQR and the "
               "rollout planner walk further deciding there than at the heel strike "
               "(docs/journal/2026-12-16-planar-headroom.md)")
_PLANAR_V0 = {"decision": "strike", "init_noise": 0.0, "push_prob": 0.0}
_PLANAR_HISTORY = (
    "v1: the disturbances the reports score (init_noise 0.005, push_prob 0.1, push_std "
    "0.02 m/s) are the id's own, and one decision point, mid-stance, for every policy (in "
    "v0 they were added by agents/conditions.py and the YAMLs, and each algorithm chose "
    "its decision point). The quick reports on v0 and on v1, and why their figures "
    "differ, rung by rung: docs/journal/2026-12-22-v1-quick-reports.md.",
    "v0: planar walker on Garcia's gait, no disturbances, decision at the heel strike, "
    "1,000-step limit (was 100, then 300).",
)

# ToeWalkerRobust-v1: ToeWalkerToeOnly-v1 as a real walker meets it (ToeWalkerEnv,
# "Robustness"). The ranges and the checks behind them: _ROBUST_WHY.
_ROBUST_PLANT = {**_3D_PLANT, "use_arch": False,
                 "params_error": {"l": 0.01, "k": 0.01, "l_fx": 0.002},
                 "slope_error": 0.000873, "servo_rate": 0.05, "servo_error": 0.0001}
_ROBUST_INTERFACE = {"action_mode": "relative", "observation": "sensed",
                     "decision": "mid_stance",
                     "sensor_noise": (0.0002, 0.0001, 0.0002, 0.001, 0.001, 0.001),
                     "sensor_delay": 1}
_ROBUST_DISTURBANCES = {"init_noise": 0.001, "push_prob": 0.1, "push_std": 0.004}
_ROBUST_WHY = (
    "params_error: the true leg length l and hip half-width k are drawn within +-0.01 m "
    "of the nominal 1 m and 0.5 m (1 % and 2 %), the toe length l_fx (where the toe tip "
    "sits) within +-0.002 m of 0.2 m (1 %): a built walker's lengths differ from its "
    "drawing by millimetres, and the point-mass model's effective lengths are less "
    "certain still. The hip mass is not drawn: with massless feet the motion does not "
    "depend on it. Checked: the true walker's gait on the paper's toe is found (Newton "
    "from the nominal gait) and reaches the env's mid-stance for every one of the draws "
    "tried (seeds 0-199: the lqr-oracle design fell back to the nominal one in none); "
    "with +-0.02 m, +-0.02 m and +-0.005 m (and the slope +-0.1 deg) the nominal LQR "
    "falls within 6 steps in half the episodes, and l_fx 0.02 m shorter moves the gait's "
    "stance off the env's mid-stance (theta never falls through it).",
    "slope_error: the true slope is the nominal (observed) one +-0.000873 rad (0.05 deg), "
    "an inclinometer's accuracy on a ramp; the gait's stance angles move by about 1 rad "
    "per rad of slope, so the slope error is of the size of the gait deviations the "
    "deviation observation scales by 0.01 rad.",
    "servo_rate 0.05 m/s: on the gait the toe's servo has about 0.14 s from the "
    "mid-stance decision to the landing, so at most about 7 mm per decision, the "
    "relative action's half-range (7.5 mm): it binds only on the largest corrections "
    "(0.02 m/s, 2.8 mm per decision, made the nominal LQR fall within 11 steps in half "
    "the episodes). servo_error 0.0001 m (0.1 mm): a hobby servo's resolution and "
    "backlash through a short horn.",
    "sensor_noise (0.0002, 0.0001, 0.0002) rad on leg pitch, hip angle and leg roll and "
    "0.001 rad/s on their rates: a filtered IMU and a hip encoder of about 0.1 mrad; "
    "(0.0005, 0.0002, 0.0005) rad and 0.002 rad/s made the nominal LQR fall within 27 "
    "steps in half the episodes. sensor_delay 1: each "
    "observation is the previous decision's (a reading, its filtering and the servo "
    "command take longer than the 0.14 s from decision to landing).",
    "pushes: probability 0.1 per step and 0.004 m/s std (forward and lateral), twice "
    "ToeWalkerToeOnly-v1's in both.",
    "What the ranges leave: the paper's fixed toe walks about 7 steps, as on "
    "ToeWalkerToeOnly-v1; the nominal LQR, designed without the delay, no further; "
    "without the delay the errors each leave it tens to hundreds of steps.",
)

TASKS: tuple[TaskSpec, ...] = (
    TaskSpec(
        id="ToeWalker-v1", entry_point=ANALYTIC_ENTRY, max_episode_steps=1000,
        summary="the paper's 3D walker; toe and lateral arch set step by step (the project's "
                "extension)",
        plant={**_3D_PLANT, "use_arch": True}, interface=_3D_INTERFACE,
        disturbances=_3D_DISTURBANCES, decision="mid_stance", decision_why=_3D_WHY,
        version_history=_3D_HISTORY, v0_kwargs=_3D_V0),
    TaskSpec(
        id="ToeWalkerToeOnly-v1", entry_point=ANALYTIC_ENTRY, max_episode_steps=1000,
        summary="the paper's 3D walker with its own configuration: toe only, arch retracted",
        plant={**_3D_PLANT, "use_arch": False}, interface=_3D_INTERFACE,
        disturbances=_3D_DISTURBANCES, decision="mid_stance", decision_why=_3D_WHY,
        version_history=_3D_HISTORY, v0_kwargs=_3D_V0),
    TaskSpec(
        id="ToeWalkerRobust-v1", entry_point=ANALYTIC_ENTRY, max_episode_steps=1000,
        summary="the paper's 3D walker, toe only, as a real walker meets it: its lengths "
                "and slope off the nominal ones, a servo with a rate bound and a tracking "
                "error, noisy sensors one decision late, larger pushes",
        plant=_ROBUST_PLANT, interface=_ROBUST_INTERFACE, disturbances=_ROBUST_DISTURBANCES,
        decision="mid_stance", decision_why=_3D_WHY,
        version_history=(
            "v1: first registered: ToeWalkerToeOnly-v1's walker, start and decision point "
            "(mid-stance) with the sensed observation, drawn walker lengths and slope "
            "error, the servo's rate bound and tracking error, sensor noise and a delay of "
            "one decision, and twice its pushes (issue 25).",),
        settings_why=_ROBUST_WHY),
    TaskSpec(
        id="ToeWalkerPlanar-v1", entry_point=ANALYTIC_ENTRY, max_episode_steps=1000,
        summary="the sagittal (planar) limit, k = 0: Garcia's walker with a toe",
        plant=_PLANAR_PLANT, interface=_PLANAR_INTERFACE, disturbances=_PLANAR_DISTURBANCES,
        decision="mid_stance", decision_why=_PLANAR_WHY, version_history=_PLANAR_HISTORY,
        v0_kwargs=_PLANAR_V0, course_id="ToeWalkerPlanarCourse-v1"),
    TaskSpec(
        id="ToeWalkerPlanarCourse-v1", entry_point=ANALYTIC_ENTRY, max_episode_steps=1000,
        summary="the planar walker on a slope course: the slope changes every 10 steps, "
                "each segment's slope drawn from the slope range",
        plant={**_PLANAR_PLANT,
               "slope_course": {"kind": "piecewise", "segment_steps": 10}},
        interface=_PLANAR_INTERFACE, disturbances=_PLANAR_DISTURBANCES,
        decision="mid_stance", decision_why=_PLANAR_WHY,
        version_history=(
            "v1: first registered: the planar held-out course of v0's reports "
            "(ToeWalkerPlanar-v0 with slope_course piecewise:10, added by "
            "agents/conditions.py), with ToeWalkerPlanar-v1's disturbances and decision "
            "point. The quick reports on the v0 course and on v1, and why their figures "
            "differ, rung by rung: docs/journal/2026-12-22-v1-quick-reports.md.",),
        v0_kwargs=None),
    TaskSpec(
        id="TreadmillWalker-v1", entry_point=BULLET_ENTRY, max_episode_steps=300,
        summary="the paper's kneed walker on its 5.5 degree treadmill, in PyBullet",
        plant={}, interface={"action_mode": "relative"},
        disturbances={"launch_noise": 0.05, "lateral_push_std": 0.03},
        decision="strike",
        decision_why=("the heel strike: the pins of the foot that has just lifted are "
                      "commanded then and held through its swing and next stance, as the "
                      "KHR-3's servo does"),
        version_history=(
            "v1: each seed draws its own launch (launch_noise 0.05, which v0's reports "
            "added outside the id; in v0 every seed gave the same launch) and a sideways hip "
            "push after the launch and after every heel strike (lateral_push_std 0.03 m/s, "
            "new): without the pushes the best fixed pins walk most launches to the step "
            "limit and per-swing heights have no headroom (docs/bullet.md, 'Headroom'). "
            "The action is relative to the tuned pins (action_mode 'relative': 0 is the "
            "tuned pins, where v0's absolute 0 was mid-travel, 10 mm, which walks a third "
            "as far; -1 and +1 are flush and retracted in both). The v0 and v1 quick "
            "reports: docs/journal/2026-12-22-v1-quick-reports.md.",
            "v0: the tuned launch without noise, 300-step limit (was 50).",),
        v0_kwargs={"launch_noise": 0.0, "lateral_push_std": 0.0, "action_mode": "absolute"},
        slope_bins=1),
)

#: The specs by id.
TASKS_BY_ID: dict[str, TaskSpec] = {t.id: t for t in TASKS}


def task(env_id: str) -> TaskSpec:
    """The spec of a registered id (``"toe_env:"`` prefix allowed); ``KeyError`` naming the
    known ids otherwise."""
    key = env_id.split(":", 1)[-1]
    try:
        return TASKS_BY_ID[key]
    except KeyError:
        raise KeyError(f"no task {env_id!r}; known: {', '.join(TASKS_BY_ID)}") from None

