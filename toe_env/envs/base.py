"""The env loop both walkers share: a plant, an interface and a reward mode.

As in dm_control's ``control.Environment`` over a ``Physics`` and a ``Task`` (and
panda-gym's ``RobotTaskEnv(robot, task)``), each env is built from three parts, and this
module's :class:`WalkerEnv` is the one loop over them:

- the **plant** (:class:`Plant`): the physics and its per-episode draws (slope, start,
  pushes, slope course, domain randomisation) and the decision point. It knows no
  Gymnasium space. (:class:`~toe_env.envs.analytic_plant.AnalyticPlant` over
  :class:`toe_env.analytic.AnalyticWalker`,
  :class:`~toe_env.envs.treadmill_plant.TreadmillPlant` over
  :class:`toe_env.bullet.walk.TreadmillWalk`.)
- the **interface** (:class:`Interface`): the action's map to pin heights, the
  observation's form, the spaces and ``observation_structure``, and the encode/decode
  between an observation and the plant's state and heights.
- the **reward mode** of :mod:`toe_env.envs.vocabulary`, which scores the plant's
  :class:`~toe_env.envs.vocabulary.StepRecord` of each step by parts.

``reset`` seeds the env's own ``np_random``, lets the plant draw the episode from it and
the interface observe it; ``step`` maps the action to heights (a bad action raises before
anything moves), lets the plant walk one step, guards against a non-finite observation
(a fall, ``"non_finite_state"``), and returns the reward's parts in ``info``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .vocabulary import RewardMode, StepRecord


@dataclass
class PlantStep:
    """What a plant reports of one walking step.

    Attributes:
        fell: the step ends the episode (a fall, or the walker falls before the next
            decision point).
        completed: the step ended in a heel strike.
        speed: the step's mean walking speed [m/s] (0 when it did not complete).
        tracking_error: the distance to the target gait (``"gait_tracking"``), None
            without one.
        info: the step's ``info`` entries (the env adds the reward's parts).
    """

    fell: bool
    completed: bool
    speed: float = 0.0
    tracking_error: float | None = None
    info: dict[str, Any] = field(default_factory=dict)


class Plant(Protocol):
    """The physics of an env (module docstring). ``rng`` is always the env's ``np_random``."""

    @property
    def slope(self) -> float: ...

    @property
    def step_error(self) -> str | None:
        """Why ``step`` cannot run now (no episode, a fall, ...), None while one runs."""

    def check_open(self, what: str) -> None:
        """Raise ``RuntimeError`` naming ``what`` if the plant can no longer be used."""

    def reset(self, rng: np.random.Generator, options: dict | None) -> dict[str, Any]:
        """Start an episode (``options`` as the env's ``reset``); returns its ``info``."""

    def step(self, heights: Any, rng: np.random.Generator) -> PlantStep:
        """Walk one step, ``heights`` set on the foot that lands at its end."""

    def end_episode(self) -> None:
        """The episode ended (terminated): ``step`` refuses until the next ``reset``."""

    def render(self, mode: str, width: int, height: int) -> np.ndarray | None: ...

    def close(self) -> None: ...


class Interface(Protocol):
    """How an agent acts on and observes a plant (module docstring)."""

    action_space: spaces.Box
    observation_space: spaces.Box
    observation_structure: dict[str, slice]

    def heights_from_action(self, action: Any) -> Any:
        """The swing foot's new heights; ``ValueError`` for a bad action."""

    def start_episode(self) -> None:
        """After the plant's reset: set what the observation refers to this episode."""

    def observe(self) -> tuple[np.ndarray, bool]:
        """The observation of the plant now, and whether its entries were all finite."""


class WalkerEnv(gym.Env):
    """The generic loop over :attr:`plant`, :attr:`interface` and :attr:`reward_fn`
    (module docstring). A subclass builds the three in its constructor, then calls
    :meth:`_compose`; it sets ``render_mode``, ``width`` and ``height``."""

    plant: Any
    """The env's plant (:class:`Plant`): the physics, its per-episode draws and the
    decision point. Public: model-based policies read the model through it."""
    interface: Any
    """The env's interface (:class:`Interface`): action map, observation form, spaces
    and the observation's decoding. Public, like :attr:`plant`."""
    width: int
    height: int

    def _compose(self, plant: Any, interface: Any, reward: RewardMode) -> None:
        """Set the three parts and the spaces (the interface's)."""
        self.plant = plant
        self.interface = interface
        self.reward_fn = reward
        self.action_space = interface.action_space
        self.observation_space = interface.observation_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.plant.check_open("reset()")
        options = reset_options(options)
        super().reset(seed=seed)
        info = self.plant.reset(self.np_random, options)
        self.interface.start_episode()
        obs, _ = self.interface.observe()
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        error = self.plant.step_error
        if error is not None:
            raise RuntimeError(error)
        heights = self.interface.heights_from_action(action)  # (a bad action moves nothing)
        out = self.plant.step(heights, self.np_random)
        obs, finite = self.interface.observe()
        fell, completed, info = out.fell, out.completed, out.info
        if not finite and not fell:  # (the physics diverged: a fall, whatever the plant said)
            fell, completed = True, False
            info["fall_reason"] = "non_finite_state"
        if fell:
            self.plant.end_episode()
        parts = self.reward_fn.parts(StepRecord(
            fell=fell, speed=out.speed, completed=completed,
            tracking_error=out.tracking_error if completed else None))
        info.update(parts)
        if self.render_mode == "human":
            self.render()
        return obs, float(sum(parts.values())), fell, False, info

    def render(self):
        self.plant.check_open("render()")
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to the constructor")
            return None
        return self.plant.render(self.render_mode, self.width, self.height)

    def close(self):
        self.plant.close()


def reset_options(options: Any) -> dict | None:
    """``reset``'s ``options`` as a dict (a mapping's copy), None for None; ``TypeError``
    naming the argument for anything else (a list's entries would otherwise be read as
    option names)."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"reset(options=...) must be a dict of option names to values, or "
                        f"None; got {type(options).__name__} {options!r}")
    return dict(options)


def delegate(owner: str, name: str) -> property:
    """A read-only property that reads ``self.<owner>.<name>`` (the env's thin view of
    its plant's and interface's public members, kept while agents read them through
    ``env.unwrapped``)."""

    def get(self):
        return getattr(getattr(self, owner), name)

    return property(get, doc=f"``{owner}.{name}`` (read-only; see the {owner}'s docs).")


def delegate_settable(owner: str, name: str) -> property:
    """As :func:`delegate`, also settable (``self.<owner>.<name> = value``)."""

    def get(self):
        return getattr(getattr(self, owner), name)

    def set_(self, value):
        setattr(getattr(self, owner), name, value)

    return property(get, set_, doc=f"``{owner}.{name}`` (settable; see the {owner}'s docs).")
