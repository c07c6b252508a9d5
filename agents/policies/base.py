"""The base layer of the policies: the interface every policy follows, its error, and the
env's height <-> action mapping that the height policies share.

A policy is anything that follows :class:`Policy`: ``name``, ``reset(env)``,
``act(obs, info) -> action`` and ``as_dict()``. ``reset`` is called after every
``env.reset`` with the (wrapped) env, so a policy can read what a person tuning pins would
know (the slope) and, for a model-based one, the model: through the env's public
``plant`` and ``interface`` (:func:`plant_of`, :func:`interface_of`; never private or
incidental attributes of the env). A policy that the env's plant or interface cannot
serve (a decision point it does not act at, an observation it cannot read) raises
:class:`PolicyError` at ``reset``, naming what it needs. ``act`` returns an action in the
env's Box [-1, 1].

A policy does not say how the env is built: the env is the task's (``gym.make(id)`` and
the condition set's disturbances). The one exception is a baseline that needs a
physically different walker, :class:`NeedsOwnWalker` (fixed heights with a retracted
pin on the analytic envs, the no-toe baseline's: no action can retract a pin,
:func:`walker_kwargs`).

Heights are physical, in metres; ``None`` means retracted (never touches).

This module imports nothing else of :mod:`agents`: every implementation builds on it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from toe_env.cli_types import format_height

__all__ = ["NeedsOwnWalker", "Policy", "PolicyError", "format_height", "height_ranges",
           "heights_to_action", "interface_of", "physical_heights", "plant_of",
           "walker_kwargs"]


class PolicyError(ValueError):
    """A policy spec or file that cannot be used, or an env that cannot serve a policy;
    the message names the problem."""


@runtime_checkable
class Policy(Protocol):
    """Every hook the evaluator and the comparison call on a policy."""

    name: str

    def reset(self, env) -> None:
        """Called after each ``env.reset`` with the (wrapped) env; a
        :class:`PolicyError` if the env's plant or interface cannot serve the policy."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """Action in [-1, 1] at this decision point."""

    def as_dict(self) -> dict:
        """JSON-ready description: ``kind``, ``name`` and the policy's settings."""


@runtime_checkable
class NeedsOwnWalker(Protocol):
    """A baseline that needs a physically different walker than the task's: the env
    arguments of that walker, ``{}`` where the task's own serves it. Only fixed heights
    with a retracted pin (:class:`agents.policies.fixed.FixedHeights` with
    ``retract=True``: the no-toe baseline) are one: on the analytic envs no action value
    retracts a pin, so the env retracts it itself (``retracted=...``), the first stance
    included. (The paper's toe is not: its arch sits at the top of its travel, an action
    of the task's own walker.)"""

    def walker_kwargs(self, env_id: str) -> dict:
        """Env constructor arguments of the walker this baseline needs on ``env_id``."""


def walker_kwargs(policy, env_id: str) -> dict:
    """The env arguments of the physically different walker ``policy`` needs on
    ``env_id`` (:class:`NeedsOwnWalker`), ``{}`` for every other policy."""
    return dict(policy.walker_kwargs(env_id)) if isinstance(policy, NeedsOwnWalker) else {}


# --------------------------------------------------------------------------------------
# The env's public parts.

def plant_of(env) -> Any:
    """The env's plant (``env.unwrapped.plant``: the physics, its episode and the decision
    point); a :class:`PolicyError` for an env without one."""
    plant = getattr(env.unwrapped, "plant", None)  # (a toe_env env has one)
    if plant is None:
        raise PolicyError(f"{type(env.unwrapped).__name__} is not a toe_env env (no plant)")
    return plant


def interface_of(env) -> Any:
    """The env's interface (``env.unwrapped.interface``: the action map, the observation's
    form and its decoding); a :class:`PolicyError` for an env without one."""
    interface = getattr(env.unwrapped, "interface", None)  # (a toe_env env has one)
    if interface is None:
        raise PolicyError(f"{type(env.unwrapped).__name__} is not a toe_env env "
                          "(no interface)")
    return interface


# --------------------------------------------------------------------------------------
# Height <-> action mapping of the env.

def height_ranges(env) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """(toe range, arch range or None) [m] of the env's action mapping."""
    return interface_of(env).height_ranges()


def heights_to_action(env, toe: float | None, arch: float | None) -> np.ndarray:
    """The action that sets (toe, arch) [m] on the next landing foot: the interface's
    inverse of its action map (``interface.action_for_heights``: absolute or, on the 3D
    ids, relative to the gait's heights), after :func:`physical_heights`."""
    toe, arch = physical_heights(env, toe, arch)
    return interface_of(env).action_for_heights(toe, arch)


def physical_heights(env, toe: float | None, arch: float | None) -> tuple[float, float | None]:
    """Heights the action can set: ``None`` (retracted) becomes the top of the range.

    No action value retracts a pin; for the analytic envs the no-toe baseline retracts it
    in the env instead (:class:`NeedsOwnWalker`), and the action is then ignored for that
    pin. The PyBullet env's "retracted" is the top of the pin's travel (flush with the
    sole). Heights above the range are refused.
    """
    toe_r, arch_r = height_ranges(env)
    t = toe_r[1] if toe is None else float(toe)
    if not toe_r[0] <= t <= toe_r[1]:
        raise PolicyError(f"toe height {format_height(t)} is outside the env's range "
                          f"{format_height(toe_r[0])} to {format_height(toe_r[1])}")
    if arch_r is None:
        return t, None
    a = arch_r[1] if arch is None else float(arch)
    if not arch_r[0] <= a <= arch_r[1]:
        raise PolicyError(f"arch height {format_height(a)} is outside the env's range "
                          f"{format_height(arch_r[0])} to {format_height(arch_r[1])}")
    return t, a
