"""The disturbance curriculum (agents/curriculum.py): the schedule, the sizes the envs get
during training, and a held-out evaluation that does not see it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import yaml

from agents import conditions as C
from agents import evaluate as E
from agents.curriculum import DisturbanceCurriculum, DisturbanceScale, curriculum_callback
from agents.policies.registry import load_policy
from agents.train import check_env_config, train
from toe_env.cli import main
from toe_env.tasks import task

ENV = "ToeWalkerPlanar-v1"
HELD_OUT = dict(task(ENV).disturbances)   # the id's own disturbances


def test_schedule_grows_linearly_from_start_to_one_at_ramp():
    cur = DisturbanceCurriculum(start=0.2, ramp=0.5)
    assert cur.scale(0.0) == pytest.approx(0.2)
    assert cur.scale(0.25) == pytest.approx(0.6)   # half-way up the ramp
    assert cur.scale(0.5) == pytest.approx(1.0)
    assert cur.scale(0.9) == 1.0 and cur.scale(1.0) == 1.0
    ps = np.linspace(0.0, 1.0, 41)
    assert np.all(np.diff([cur.scale(p) for p in ps]) >= 0.0)
    assert DisturbanceCurriculum().as_dict() == {"start": 0.1, "ramp": 0.5}
    assert DisturbanceCurriculum.from_config({"start": 0.2, "ramp": 0.5}) == cur
    assert DisturbanceCurriculum.from_config(None) is None


@pytest.mark.parametrize("kwargs, word", [({"start": -0.1}, "start"), ({"start": 1.5}, "start"),
                                          ({"ramp": 0.0}, "ramp"), ({"ramp": float("nan")}, "ramp")])
def test_bad_schedule_is_named(kwargs, word):
    with pytest.raises(ValueError, match=f"curriculum {word}"):
        DisturbanceCurriculum(**kwargs)


def test_scaled_env_starts_and_pushes_with_the_scaled_sizes():
    """The start state's deviation from the noise-free start is ``scale`` times the full
    one (same seed), and the push size is ``scale`` times the held-out one."""
    env = gym.make(ENV, observation="absolute", decision="strike")  # (the start, at the strike)
    wrapped = DisturbanceScale(env, 0.0)
    quiet = wrapped.reset(seed=7)[0].astype(float)
    wrapped.set_disturbance_scale(1.0)
    full = wrapped.reset(seed=7)[0].astype(float) - quiet
    wrapped.set_disturbance_scale(0.3)
    third = wrapped.reset(seed=7)[0].astype(float) - quiet
    assert np.abs(full).max() > 1e-4   # the noise is there
    np.testing.assert_allclose(third, 0.3 * full, atol=1e-6)
    assert env.unwrapped.plant.push_std == pytest.approx(0.3 * HELD_OUT["push_std"])
    assert env.unwrapped.plant.push_prob == HELD_OUT["push_prob"]   # as often, only smaller
    with pytest.raises(ValueError, match="disturbance scale"):
        wrapped.set_disturbance_scale(1.5)
    env.close()


def test_env_without_disturbances_is_refused_by_name():
    with pytest.raises(ValueError, match="CartPole-v1 has no init_noise, push_std"):
        DisturbanceScale(gym.make("CartPole-v1"))


def test_training_envs_get_the_scheduled_sizes_at_every_rollout():
    """The callback train() uses sets every training env's sizes at each rollout start to
    the schedule's at num_timesteps / total."""
    from stable_baselines3 import PPO

    from agents.train import _make_venv

    cur = DisturbanceCurriculum(start=0.1, ramp=0.5)
    total = 1024
    venv = _make_venv(ENV, 2, 0, dict(HELD_OUT), "dummy", None, cur.scale(0.0))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0,
                device="cpu")
    cb = curriculum_callback(cur, total)
    model.learn(total, callback=cb)
    # rollouts of 2 x 64 steps: a new scale at each of the first four, then 1 from 512 on
    assert cb.scales == [(n, pytest.approx(cur.scale(n / total))) for n in (0, 128, 256, 384, 512)]
    assert [s for _, s in cb.scales] == sorted(s for _, s in cb.scales)
    assert venv.get_attr("disturbance_scale") == [1.0, 1.0]
    assert [p.push_std for p in venv.get_attr("plant")] == [
        pytest.approx(HELD_OUT["push_std"])] * 2
    venv.close()


def test_curriculum_run_is_evaluated_on_the_unchanged_held_out_set(tmp_path):
    """``train --curriculum`` records the curriculum; evaluating its run uses the held-out
    sizes (not the curriculum's): the episodes are those of the same policy on an env made
    with the held-out kwargs."""
    rd = tmp_path / "cur"
    assert main(["train", "--env", ENV, "--n-timesteps", "512", "--n-envs", "2",
                 "--curriculum", "--run-dir", str(rd), "--no-progress"]) == 0
    cfg = yaml.safe_load((rd / "config.yml").read_text())
    assert cfg["curriculum"] == {"start": 0.1, "ramp": 0.5}
    # the id's own task (the sizes are scaled in training only)
    assert not cfg["hyperparams"].get("env_kwargs")
    policy = load_policy(str(rd), ENV)
    assert E.policy_env_kwargs(policy, ENV) == {}
    cset = C.evaluation_set(ENV, n_per_bin=2)
    assert cset.env_kwargs == {}  # the held-out set is gym.make(ENV), its disturbances the id's
    episodes = E.run_policy(ENV, policy, cset)
    env = gym.make(ENV)
    assert env.unwrapped.plant.push_std == HELD_OUT["push_std"]  # at full size
    again = [E.rollout(env, load_policy(str(rd), ENV), c) for c in cset.conditions]
    assert [e.steps for e in episodes] == [e.steps for e in again]
    assert [e.speed for e in episodes] == [e.speed for e in again]


def test_resumed_curriculum_run_continues_the_schedule(tmp_path):
    """A resume makes its envs at the scale of the checkpoint it starts from (not at the
    start's), and finishes at the full sizes."""
    from agents.train import _scale_at, resume

    cur = DisturbanceCurriculum()
    assert _scale_at(cur, 0, 2048) == pytest.approx(0.1)
    assert _scale_at(cur, 512, 2048) == pytest.approx(0.1 + 0.9 * 0.5)
    assert _scale_at(None, 512, 2048) is None
    rd = tmp_path / "run"
    train(ENV, "ppo", run_dir=rd, n_timesteps=1024, n_envs=2, checkpoint_freq=256,
          progress=False, curriculum=cur)
    (rd / "state.json").unlink()
    (rd / "model.zip").unlink()
    res = resume(rd, progress=False)
    assert res.num_timesteps == 1024


def test_curriculum_on_an_env_without_disturbances_is_refused_before_a_run_dir():
    with pytest.raises(ValueError, match="has no init_noise, push_std"):
        check_env_config("CartPole-v1", {}, None, DisturbanceCurriculum())
