"""The registered ids are the tasks of toe_env.tasks: one spec each, registered as it is."""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.error import DeprecatedEnv

import toe_env
from toe_env.tasks import TASKS, TASKS_BY_ID, TaskSpec, task


def test_every_spec_is_registered_with_its_own_kwargs_and_limit():
    assert toe_env.ENV_IDS == [t.id for t in TASKS]
    for t in TASKS:
        spec = gym.spec(t.id)
        assert spec.entry_point == t.entry_point
        assert spec.max_episode_steps == t.max_episode_steps
        assert dict(spec.kwargs) == t.kwargs


@pytest.mark.parametrize("env_id", toe_env.ANALYTIC_ENV_IDS)
def test_analytic_env_takes_the_spec_decision_point(env_id):
    env = gym.make(env_id)
    try:
        assert env.unwrapped.decision == task(env_id).decision
    finally:
        env.close()


@pytest.mark.parametrize("v1", [t for t in TASKS if t.v0_kwargs is not None],
                         ids=lambda t: t.id)
def test_v0_is_deprecated_in_favour_of_v1(v1: TaskSpec):
    with pytest.raises(DeprecatedEnv, match=f"{v1.name}-v1"):
        gym.make(f"toe_env:{v1.name}-v0")


def test_every_spec_has_a_version_history_naming_its_version():
    for t in TASKS:
        assert t.version_history and t.version_history[0].startswith(f"v{t.version}:")
        assert t.decision_why


def test_course_ids_are_registered_tasks():
    for t in TASKS:
        if t.course_id is not None:
            assert t.course_id in TASKS_BY_ID
            assert "slope_course" in TASKS_BY_ID[t.course_id].plant


def test_task_lookup_names_the_known_ids():
    assert task("toe_env:ToeWalker-v1") is TASKS_BY_ID["ToeWalker-v1"]
    with pytest.raises(KeyError, match="ToeWalkerPlanar-v1"):
        task("ToeWalker-v0")


def test_a_spec_refuses_settings_given_twice_or_a_second_decision():
    base = dict(id="X-v1", entry_point="m:E", max_episode_steps=10, summary="",
                decision="strike", decision_why="", version_history=("v1: x",))
    with pytest.raises(ValueError, match="set twice"):
        TaskSpec(plant={"a": 1}, interface={"a": 2}, disturbances={}, **base)
    with pytest.raises(ValueError, match="not the task's"):
        TaskSpec(plant={}, interface={"decision": "mid_stance"}, disturbances={}, **base)
