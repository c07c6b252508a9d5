"""A training curriculum on the disturbance size: small disturbances first, the held-out
sizes later.

The analytic walker's disturbances are the start state's noise ``init_noise`` [rad,
rad/s] and the pushes' size ``push_std`` [m/s] (docs/env.md); their held-out sizes are
those of the id's task (``toe_env.tasks``). With a curriculum (``toe-walker train
--curriculum``) every training env is wrapped in :class:`DisturbanceScale`, and
:class:`CurriculumCallback` sets the scale ``s`` of both sizes from the training
progress ``p = num_timesteps / n_timesteps`` (the run's
total, so a resumed run continues where it was):

    s(p) = start + (1 - start) * min(p / ramp, 1)

i.e. ``start`` times the held-out sizes at the first step, growing linearly to the
held-out sizes at ``ramp`` of the training and held there to the end. The push
probability ``push_prob`` is not scaled (the pushes come as often; they are smaller).
A scale takes effect at the next reset (the start noise) and the next push.

Only training is changed: evaluation builds its own envs with the held-out sizes
(``agents/evaluate.py``), whatever the run was trained with.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, cast

import gymnasium as gym
import numpy as np

#: The plant attributes a curriculum scales (public, settable members of the analytic
#: env's plant, :class:`toe_env.envs.analytic_plant.AnalyticPlant`).
SCALED_ATTRS = ("init_noise", "push_std")


@dataclass(frozen=True)
class DisturbanceCurriculum:
    """The schedule of the disturbance scale (module docstring).

    Attributes:
        start: the scale at the start of training, a fraction of the held-out sizes in
            [0, 1] (default 0.1).
        ramp: the fraction of the training, in (0, 1], over which the scale grows
            linearly from ``start`` to 1 (default 0.5: the held-out sizes from half-way
            on).
    """
    start: float = 0.1
    ramp: float = 0.5

    def __post_init__(self) -> None:
        for name, lo_open in (("start", False), ("ramp", True)):
            v = getattr(self, name)
            ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                  and (0.0 < v if lo_open else 0.0 <= v) and v <= 1.0)
            if not ok:
                where = "(0, 1]" if lo_open else "[0, 1]"
                raise ValueError(f"curriculum {name} must be a number in {where}, got {v!r}")

    def scale(self, progress: float) -> float:
        """The disturbance scale at ``progress`` (done / total timesteps, clipped to [0, 1])."""
        p = min(max(float(progress), 0.0), 1.0)
        return self.start + (1.0 - self.start) * min(p / self.ramp, 1.0)

    def as_dict(self) -> dict:
        """What config.yml keeps (``from_config`` reads it back)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_config(cls, value: Any) -> DisturbanceCurriculum | None:
        """The curriculum of a run's config.yml entry: None (no curriculum) or a dict of
        :meth:`as_dict`; anything else is a ValueError naming it."""
        if value is None:
            return None
        if not isinstance(value, dict) or not set(value) <= {"start", "ramp"}:
            raise ValueError(f"curriculum must be null or a dict with start and ramp, "
                             f"got {value!r}")
        return cls(**value)


class DisturbanceScale(gym.Wrapper):
    """An analytic walker env whose disturbance sizes are a settable fraction of its own.

    The full sizes are the env's ``init_noise`` (6,) [rad, rad/s] and ``push_std`` [m/s] as
    made; :meth:`set_disturbance_scale` sets the env's sizes to ``scale`` times them.

    Args:
        env: an env whose plant (``env.unwrapped.plant``) has the attributes
            :data:`SCALED_ATTRS` (the analytic env's); another is a ValueError naming it.
        scale: the starting scale, in [0, 1] (default 1: the env as made).
    """

    def __init__(self, env: gym.Env, scale: float = 1.0):
        super().__init__(env)
        #: The env's plant, whose sizes are scaled.
        self.plant: Any = cast(Any, getattr(env.unwrapped, "plant", None))  # (checked below)
        missing = [a for a in SCALED_ATTRS if not hasattr(self.plant, a)]
        if missing:
            name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
            raise ValueError(f"a disturbance curriculum scales {', '.join(SCALED_ATTRS)}; "
                             f"{name} has no {', '.join(missing)}")
        #: The env's own sizes: ``init_noise`` (6,) [rad, rad/s] and ``push_std`` [m/s].
        self.full_init_noise = np.array(self.plant.init_noise, dtype=np.float64)
        self.full_push_std = float(self.plant.push_std)
        self.disturbance_scale = 1.0
        self.set_disturbance_scale(scale)

    def set_disturbance_scale(self, scale: float) -> None:
        """Set the env's disturbance sizes to ``scale`` (in [0, 1]) times the full ones."""
        s = float(scale)
        if not 0.0 <= s <= 1.0:
            raise ValueError(f"disturbance scale must lie in [0, 1], got {scale!r}")
        self.plant.init_noise = self.full_init_noise * s
        self.plant.push_std = self.full_push_std * s
        self.disturbance_scale = s


def curriculum_callback(curriculum: DisturbanceCurriculum, total: int):
    """An SB3 callback that sets the training envs' disturbance scale (they must be wrapped
    in :class:`DisturbanceScale`) from ``num_timesteps / total`` at the start of training
    and of every rollout; ``scales`` records (num_timesteps, scale) at each change."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CurriculumCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.scales: list[tuple[int, float]] = []

        def _set(self) -> None:
            s = curriculum.scale(self.num_timesteps / max(total, 1))
            if not self.scales or self.scales[-1][1] != s:
                self.training_env.env_method("set_disturbance_scale", s)
                self.scales.append((int(self.num_timesteps), s))

        def _on_training_start(self) -> None:
            self._set()

        def _on_rollout_start(self) -> None:
            self._set()

        def _on_step(self) -> bool:
            return True

    return CurriculumCallback()
