"""The named policies and the one way to load a policy from a spec.

Named policies (``none``, ``paper``, ``hand-tuned``, ``hand-tuned-per-slope``, ``lqr``,
``lqr-oracle``, ``lqr-predictor``, ``lqr-oracle-predictor``, ``mpc``, ``rollout``) are the
entries of one registry, :data:`NAMED_POLICIES`; a new one is one :func:`register_policy`
call here.
:func:`load_policy` also takes a heights JSON file or an SB3 run directory.

This is the only module that imports every implementation of :mod:`agents.policies`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import toe_env
from toe_env.tasks import TASKS_BY_ID

from ..rundir import read_run_config
from .base import Policy, PolicyError
from .fixed import (
    FixedHeights,
    SlopeScheduledHeights,
    default_hand_tuned_path,
    heights_file_spec,
    load_heights_json,
    no_toe_policy,
    paper_policy,
)
from .lqr import LQRPolicy
from .mpc import ModelPredictiveHeights, RolloutHeights
from .residual import ResidualPolicy
from .sb3 import SB3Policy


@dataclass(frozen=True)
class NamedPolicy:
    """A registry entry: ``make(env_id, runs_root)`` builds the policy."""

    name: str
    help: str
    make: Callable[[str, Path], Policy]


#: The policies ``--policy NAME`` knows, by name (:func:`register_policy`).
NAMED_POLICIES: dict[str, NamedPolicy] = {}

#: Trained agents shipped with the package (``--policy pretrained:NAME``):
#: ``PRETRAINED_DIR/<ENV_ID>/<NAME>/`` is the run directory (model, config, state,
#: versions, normalisation statistics, a residual run's base heights) of one training
#: seed of a committed report, NAME the algo (``ppo``, ``ars``) or, for a residual agent
#: trained on a base policy, the algo and ``-residual`` (``ppo-residual``); a course id's
#: (``ToeWalkerPlanarCourse-v1``) are runs trained on the id it is the course of, scored on
#: it as its ``compare --course`` report scores them; ``PRETRAINED_DIR/README.md`` names
#: the report, the seed and the figures it reproduces.
PRETRAINED_DIR = Path(__file__).resolve().parent.parent / "pretrained"
PRETRAINED_PREFIX = "pretrained:"
PRETRAINED_RESIDUAL = "-residual"


def pretrained_agents() -> list[tuple[str, str]]:
    """The shipped agents, (env id, NAME), sorted."""
    return sorted((p.parent.parent.name, p.parent.name)
                  for p in PRETRAINED_DIR.glob("*/*/model.zip"))


def pretrained_run(spec: str, env_id: str) -> Path:
    """The run directory of the shipped agent ``pretrained:NAME`` on ``env_id``; a
    :class:`PolicyError` naming the shipped ones, id by id, if there is none."""
    name = spec[len(PRETRAINED_PREFIX):]
    run = PRETRAINED_DIR / env_id / name
    if not (run / "model.zip").is_file():
        by_id: dict[str, list[str]] = {}
        for e, n in pretrained_agents():
            by_id.setdefault(e, []).append(PRETRAINED_PREFIX + n)
        shipped = "; ".join(f"{e}: {', '.join(ns)}" for e, ns in by_id.items()) or "none"
        raise PolicyError(f"no pretrained agent {name!r} for {env_id}; shipped: {shipped}")
    return run


def pretrained_name(run: Path) -> str:
    """The policy name of a shipped agent's trained part, from its folder: ``PPO
    pretrained``, ``PPO residual pretrained`` (a residual agent is then named ``... on``
    its base by :class:`~agents.policies.residual.ResidualPolicy`)."""
    residual = run.name.endswith(PRETRAINED_RESIDUAL)
    algo = run.name[: -len(PRETRAINED_RESIDUAL)] if residual else run.name
    return f"{algo.upper()}{' residual' if residual else ''} pretrained"


def register_policy(name: str, help: str):
    """Decorator: register ``make(env_id, runs_root) -> Policy`` under ``name``."""
    def deco(make: Callable[[str, Path], Policy]):
        if name in NAMED_POLICIES:
            raise ValueError(f"policy name {name!r} is already registered")
        NAMED_POLICIES[name] = NamedPolicy(name, help, make)
        return make

    return deco


@register_policy("none", "both pins retracted")
def _none(env_id: str, runs_root: Path) -> Policy:
    return no_toe_policy()


@register_policy("paper", "the paper's toe height, 8.94 mm")
def _paper(env_id: str, runs_root: Path) -> Policy:
    return paper_policy()


@register_policy("tuned-pins", "the treadmill walker's own tuned pins (toe 0.8 mm, arch "
                 "flush: toe_env.bullet.tuned.TUNED_PINS, found with the walk's tuning); "
                 "treadmill ids only")
def _tuned_pins(env_id: str, runs_root: Path) -> Policy:
    _treadmill_only("tuned-pins", env_id, "no pins of its own tuned: use hand-tuned")
    from toe_env.bullet.tuned import TUNED_PINS  # (lazy: it loads pybullet)

    return FixedHeights(*TUNED_PINS, name="tuned pins")


def _treadmill_only(name: str, env_id: str, instead: str) -> None:
    """A :class:`PolicyError` naming ``name`` unless ``env_id`` is a treadmill id."""
    if env_id not in toe_env.BULLET_ENV_IDS:
        raise PolicyError(f"'{name}' serves the treadmill ids only; {env_id} has {instead}")


@register_policy("sim-planner", "a planner with the simulator as its model, on treadmill "
                 "ids: at each strike it tries pins around the tuned ones in 2-strike "
                 "rollouts of the saved world under the task's pushes and keeps the best "
                 "(agents/sim_planner.py, task_planner); an upper reference, it reads the "
                 "world")
def _sim_planner(env_id: str, runs_root: Path) -> Policy:
    _treadmill_only("sim-planner", env_id, "no PyBullet world to plan in: use rollout")
    from ..sim_planner import task_planner  # (lazy: it loads pybullet)

    return task_planner(env_id)


def _hand_tuned_file(env_id: str, runs_root: Path) -> Path:
    p = default_hand_tuned_path(env_id, runs_root)
    if not p.exists():
        raise PolicyError(f"no hand-tuned heights for {env_id} at {p}; run "
                          f"`toe-walker tune-heights --env {env_id}` first or pass the file")
    return p


@register_policy("hand-tuned", "the heights of `tune-heights` (RUNS/tune/ENV/heights.json)")
def _hand_tuned(env_id: str, runs_root: Path) -> Policy:
    return load_heights_json(_hand_tuned_file(env_id, runs_root))


@register_policy("hand-tuned-per-slope", "the per-slope-bin heights of the same file")
def _hand_tuned_per_slope(env_id: str, runs_root: Path) -> Policy:
    return load_heights_json(_hand_tuned_file(env_id, runs_root), per_slope=True)


@register_policy("lqr", "the model-based step-to-step LQR controller, at the env's decision "
                 "point: heel strike or mid-stance (agents/policies/lqr.py)")
def _lqr(env_id: str, runs_root: Path) -> Policy:
    return LQRPolicy()


@register_policy("lqr-oracle", "the same LQR designed on the episode's true walker and slope "
                 "(plant.true_params, plant.true_slope: ToeWalkerRobust-v1 draws them), "
                 "which a real robot does not know; an upper reference for lqr")
def _lqr_oracle(env_id: str, runs_root: Path) -> Policy:
    return LQRPolicy(name="LQR oracle", oracle=True)


@register_policy("lqr-predictor", "the same LQR acting on the decision state predicted from "
                 "an observation sensor_delay decisions late (ToeWalkerRobust-v1: one) "
                 "with its linearised map and the heights it commanded since; the plain "
                 "LQR without a delay (agents/policies/lqr.py); an upper reference for "
                 "the delay")
def _lqr_predictor(env_id: str, runs_root: Path) -> Policy:
    return LQRPolicy(name="LQR predictor", predict=True)


@register_policy("lqr-oracle-predictor", "lqr-oracle with lqr-predictor's prediction over "
                 "the sensor delay: the true walker and the delay known")
def _lqr_oracle_predictor(env_id: str, runs_root: Path) -> Policy:
    return LQRPolicy(name="LQR oracle predictor", oracle=True, predict=True)


@register_policy("mpc", "model-predictive heights, on an env deciding at the heel strike: at "
                 "each heel strike, the toe of a grid whose rollout of the exact model (no "
                 "pushes, later steps at the per-slope hand-tuned heights) survives and ends "
                 "nearest their gait (agents/policies/mpc.py)")
def _mpc(env_id: str, runs_root: Path) -> Policy:
    reference = load_heights_json(_hand_tuned_file(env_id, runs_root), per_slope=True)
    assert isinstance(reference, SlopeScheduledHeights)  # (per_slope=True)
    return ModelPredictiveHeights(reference=reference)


@register_policy("rollout", "a Monte-Carlo rollout planner, on an env deciding at "
                 "mid-stance: the toe of a grid whose rollouts of the exact model under "
                 "sampled pushes survive longest, later stances at the hand-tuned heights "
                 "(agents/policies/mpc.py, RolloutHeights)")
def _rollout(env_id: str, runs_root: Path) -> Policy:
    reference = load_heights_json(_hand_tuned_file(env_id, runs_root))
    assert isinstance(reference, FixedHeights)  # (the global heights)
    return RolloutHeights(reference=reference)


def load_policy(spec: str, env_id: str, runs_root: str | Path = "runs") -> Policy:
    """A policy from a spec: a name of :data:`NAMED_POLICIES`, a tune-heights JSON file
    (``FILE`` or ``FILE:per-slope``), an SB3 run directory trained on ``env_id``, or
    ``pretrained:NAME``, the shipped agent of :data:`PRETRAINED_DIR`."""
    s = str(spec)
    if s in NAMED_POLICIES:
        return NAMED_POLICIES[s].make(env_id, Path(runs_root))
    per_slope = s.endswith(":per-slope")
    path = Path(s[: -len(":per-slope")] if per_slope else s)
    name = None
    if s.startswith(PRETRAINED_PREFIX):
        path = pretrained_run(s, env_id)
        name = pretrained_name(path)
    if path.is_dir():
        pol = SB3Policy(path, name=name)
        # (a run is scored on its id's course variant too, as compare --course scores it)
        course = TASKS_BY_ID[pol.env_id].course_id if pol.env_id in TASKS_BY_ID else None
        if env_id not in (pol.env_id, course):
            raise PolicyError(f"run dir {path} was trained on {pol.env_id}, not {env_id}")
        residual = read_run_config(path).get("residual")
        if residual:   # trained with --residual: its action corrects the base's
            # (a heights-file base was copied into the run dir by train)
            root = path if heights_file_spec(residual["base"]) else runs_root
            return ResidualPolicy(pol, make_base(residual["base"], env_id, root),
                                  residual["scale"])
        return pol
    if path.suffix == ".json":
        return load_heights_json(path, per_slope=per_slope)
    if not path.exists():
        raise PolicyError(f"policy {spec!r} is neither one of {', '.join(NAMED_POLICIES)}, "
                          "pretrained:NAME, nor an existing run directory or heights JSON "
                          "file")
    raise PolicyError(f"policy file {path} is not a run directory or a .json heights file")


def make_base(base, env_id: str | None, runs_root: str | Path = "runs") -> Policy:
    """A residual agent's base policy (:mod:`agents.policies.residual`): ``base`` itself
    (a policy object), the named policy of :data:`NAMED_POLICIES`, or the heights of a
    tune-heights JSON file (``FILE.json``, ``FILE.json:per-slope`` for its per-slope
    schedule; a relative FILE is read from ``runs_root``). Anything else is a ValueError
    naming the known bases."""
    if not isinstance(base, str):
        return base
    spec = heights_file_spec(base)
    if spec is not None:
        return load_heights_json(Path(runs_root) / spec[0], per_slope=spec[1])
    if base not in NAMED_POLICIES:
        raise ValueError(f"unknown residual base {base!r}; known: {', '.join(NAMED_POLICIES)}, "
                         "or a tune-heights file FILE.json[:per-slope]")
    if env_id is None:
        raise ValueError(f"residual base {base!r} needs the env id (this env has no spec)")
    return NAMED_POLICIES[base].make(env_id, Path(runs_root))
