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

Copies go on. ``pickle`` and ``copy.deepcopy`` of an env build a new env from the
constructor's arguments (``gymnasium.utils.EzPickle``) and, when the original has an
episode, replay it there: the same reset (the state of ``np_random`` just before the
plant drew the episode, and the reset's options) and the same heights step by step. Both
plants are deterministic given those (the treadmill rebuilds its PyBullet world at every
reset), so a copy made mid-episode is at the original's state bit for bit and steps on as
the original does, each in its own world. Replay, not a saved physics state: PyBullet's
``saveState``/``restoreState`` (in one client, or a ``.bullet`` file restored into
another) puts back positions, velocities and joints exactly but not the contact caches of
contacts that began or ended since, and a walking step of the treadmill walker then
differs by about 1e-5 in its state, growing to a different walk within a few steps
(docs/bullet.md, "Headroom"). A copy costs the replay's steps. What changed the world
outside ``reset``/``step`` (a planner's trial steps and restores, a push applied to the
physics directly, a frame observer) is not part of the episode a copy replays.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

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

    #: The decision point: ``"strike"`` (the action is taken at each heel strike) or
    #: ``"mid_stance"`` (at mid-stance of the stance before the foot lands).
    decision: str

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


def numpy_floats(info: dict[str, Any]) -> dict[str, Any]:
    """``info`` with each top-level Python ``float`` as a ``numpy.float64`` (a subclass of
    ``float``, so ``float()``, ``math`` and JSON take it as before): readers that take an
    entry's dtype from the value, such as TorchRL's ``default_info_dict_reader``, need the
    ``dtype``. The other entries (ints, bools, strings, tuples, dicts) are left as they are."""
    return {k: np.float64(v) if type(v) is float else v for k, v in info.items()}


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
    copied_settings: tuple[str, ...] = ()
    """Plant attributes a copy takes over from the original before it replays the episode
    (settable ones that a curriculum may change between episodes)."""
    _episode: dict[str, Any] | None = None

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
        self._episode = {"rng": copy.deepcopy(self.np_random.bit_generator.state),
                         "options": copy.deepcopy(options), "heights": [],
                         "settings": {k: copy.deepcopy(getattr(self.plant, k))
                                      for k in self.copied_settings}}
        info = self.plant.reset(self.np_random, options)
        self.interface.start_episode()
        obs, _ = self.interface.observe()
        if self.render_mode == "human":
            self.render()
        return obs, numpy_floats(info)

    def step(self, action):
        error = self.plant.step_error
        if error is not None:
            raise RuntimeError(error)
        heights = self.interface.heights_from_action(action)  # (a bad action moves nothing)
        return self._step_heights(heights)

    def _step_heights(self, heights: Any, render: bool = True):
        """``step`` after the action's map: walk one step with ``heights``."""
        if self._episode is not None:
            self._episode["heights"].append(copy.deepcopy(heights))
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
        if render and self.render_mode == "human":
            self.render()
        return obs, float(sum(parts.values())), fell, False, numpy_floats(info)

    def render(self):
        self.plant.check_open("render()")
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to the constructor")
            return None
        return self.plant.render(self.render_mode, self.width, self.height)

    def close(self):
        self.plant.close()
        self._episode = None

    # ---- copies that go on (module docstring) ------------------------------------------
    def __getstate__(self):
        state = EzPickle.__getstate__(self)
        if self._episode is not None and not getattr(self.plant, "closed", False):
            state["episode"] = copy.deepcopy(self._episode)
            state["np_random"] = copy.deepcopy(self.np_random.bit_generator.state)
            state["settings"] = {k: copy.deepcopy(getattr(self.plant, k))
                                 for k in self.copied_settings}
        return state

    def __setstate__(self, state):
        EzPickle.__setstate__(self, state)
        if state.get("episode") is not None:
            self._replay(state["episode"])
            for k, v in state["settings"].items():
                setattr(self.plant, k, v)
            self._np_random = _generator(state["np_random"])

    def _replay(self, episode: dict[str, Any]) -> None:
        """Play ``episode`` (a reset and its heights) in this env, without rendering."""
        for k, v in episode["settings"].items():
            setattr(self.plant, k, copy.deepcopy(v))
        self._np_random = _generator(episode["rng"])
        self._episode = {**episode, "heights": []}
        self.plant.reset(self.np_random, copy.deepcopy(episode["options"]))
        self.interface.start_episode()
        for h in episode["heights"]:
            if self.plant.step_error is not None:
                raise RuntimeError(f"replaying a copied episode: {self.plant.step_error}")
            self._step_heights(copy.deepcopy(h), render=False)


def _generator(state: dict[str, Any]) -> np.random.Generator:
    """A generator in the bit-generator state ``state`` (``bit_generator.state``)."""
    bits = getattr(np.random, state["bit_generator"])()
    bits.state = copy.deepcopy(state)
    return np.random.Generator(bits)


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
