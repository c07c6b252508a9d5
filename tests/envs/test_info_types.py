"""Every ``info`` entry of every registered id keeps one type: at the reset and on every
step, walking and falling, retracted pins or not. A reader that takes the format of an
entry from the first ``info`` it sees (TorchRL's info-dict reader builds its spec so)
then reads every later one."""

from __future__ import annotations

import math
from collections import defaultdict

import gymnasium as gym
import pytest

import toe_env
from toe_env.tasks import TASKS


def _types(path: str, value, out: set) -> None:
    """Add ``(path, type name)`` of ``value`` to ``out``, and those of a tuple's entries
    (``path[]``) and a dict's values (``path{}``), recursively."""
    out.add((path, type(value).__name__))
    if isinstance(value, tuple | list):
        for v in value:
            _types(path + "[]", v, out)
    elif isinstance(value, dict):
        for v in value.values():
            _types(path + "{}", v, out)


def _reset_options(env_id: str, env) -> list[dict | None]:
    """The resets to drive: the id's own draws, and on the analytic ids also a given
    slope and a start with both pins retracted (the heights ``None``, as the "no toe"
    baseline's first stance)."""
    if env_id in toe_env.BULLET_ENV_IDS:
        return [None, None, {"slope": math.radians(5.0)}]
    lo, hi = env.unwrapped.slope_range
    return [None, None, {"slope": 0.5 * (lo + hi)},
            {"heights": {"toe": None, "arch": None}}]


@pytest.mark.parametrize("env_id", [t.id for t in TASKS])
def test_every_info_entry_keeps_one_type(env_id: str) -> None:
    env = gym.make(env_id)
    env.action_space.seed(0)
    seen: set = set()
    falls = 0
    try:
        for seed, options in enumerate(_reset_options(env_id, env)):
            _, info = env.reset(seed=seed, options=options)
            for key, value in info.items():
                _types(key, value, seen)
            for _ in range(12):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                for key, value in info.items():
                    _types(key, value, seen)
                if terminated or truncated:
                    falls += terminated
                    break
    finally:
        env.close()
    assert falls, "no episode fell: the fall's info went unchecked"
    by_path = defaultdict(set)
    for path, name in seen:
        by_path[path].add(name)
    mixed = {path: sorted(names) for path, names in by_path.items() if len(names) > 1}
    assert not mixed, f"{env_id}: info entries of more than one type: {mixed}"
    # the numbers are numpy float64 scalars (nor None for a retracted pin): Python floats
    # too, and with the dtype TorchRL's info reader takes
    for key in ("slope", "toe_height", "arch_height", "speed", "step_time", "reward_alive"):
        assert by_path[key] == {"float64"}, (key, by_path[key])
    assert by_path["fall_reason"] == {"str"}
