"""The algorithm registry (PPO, SAC, TD3, TQC, CrossQ, ARS), mid-stance training, the
residual-on-LQR env and rl-zoo3's Optuna path, on tiny budgets (planar env)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import toe_env
from agents.evaluate import policy_env_kwargs
from agents.policies.base import PolicyError
from agents.policies.lqr import LQRPolicy
from agents.policies.registry import load_policy, make_base
from agents.policies.residual import ResidualPolicy
from agents.policies.sb3 import SB3Policy
from agents.residual import ResidualEnv
from agents.rundir import ALGO_NAMES, ALGO_SPECS, ALGOS, OFF_POLICY, read_run_config
from agents.train import hyperparams_path, load_hyperparams, parse_env_kwargs, prepare, train
from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"
NEW_ALGOS = ("tqc", "crossq", "ars")


def test_registry_names_every_algo_and_its_class():
    assert set(ALGO_NAMES) == {"ppo", "sac", "td3", "tqc", "crossq", "ars"}
    for name, spec in ALGO_SPECS.items():
        cls = ALGOS[name]
        assert cls.__name__ == spec.class_name and cls.__module__.startswith(spec.module)
    assert set(OFF_POLICY) == {"sac", "td3", "tqc", "crossq"}
    with pytest.raises(ValueError, match="unknown algo 'dqn'.*crossq"):
        ALGOS["dqn"]


@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_every_algo_has_hyperparameters_for_every_env(algo):
    """Each algorithm's YAML has an entry per registered env id, and each entry builds the
    algorithm's constructor kwargs (unknown keys would fail in the constructor below)."""
    with open(hyperparams_path(algo)) as f:
        table = yaml.safe_load(f)
    missing = [env_id for env_id in toe_env.ENV_IDS if env_id not in table]
    assert not missing, f"{algo}.yml lacks {missing}"
    import inspect

    accepted = set(inspect.signature(ALGOS[algo].__init__).parameters)
    for env_id in toe_env.ENV_IDS:
        prep = prepare(load_hyperparams(algo, env_id), algo, n_actions=2)
        unknown = set(prep.model_kwargs) - accepted
        assert not unknown, f"{algo}.yml[{env_id}] has keys {algo} does not take: {unknown}"


@pytest.mark.parametrize("algo", NEW_ALGOS)
def test_new_algo_trains_checkpoints_and_acts(tmp_path, algo):
    n = 200
    hp = load_hyperparams(algo, ENV)
    if algo in OFF_POLICY:   # so that the tiny run makes (cheap) gradient steps
        hp.update(learning_starts=100, batch_size=64)
    conf = tmp_path / f"{algo}.yml"
    conf.write_text(yaml.safe_dump({ENV: hp}))
    t0 = time.perf_counter()
    res = train(ENV, algo, run_dir=tmp_path / algo, n_timesteps=n, checkpoint_freq=100,
                progress=False, n_envs=1, conf_file=conf)
    seconds = time.perf_counter() - t0
    print(f"{algo}: {res.num_timesteps} env steps in {seconds:.1f} s "
          f"({res.num_timesteps / seconds:.0f} steps/s, incl. setup)")
    assert res.num_timesteps >= n
    buffers = list((tmp_path / algo / "checkpoints").glob("replay_buffer_*_steps.pkl"))
    assert bool(buffers) == (algo in OFF_POLICY)
    model = ALGOS[algo].load(str(tmp_path / algo / "model.zip"), device="cpu")
    if algo in OFF_POLICY:
        assert model._n_updates > 0
    # the trained model is a policy for the evaluator
    pol = SB3Policy(tmp_path / algo)
    env = gym.make(ENV)
    obs, info = env.reset(seed=0)
    pol.reset(env)
    a = pol.act(obs, info)
    assert a.shape == env.action_space.shape and np.all(np.abs(a) <= 1.0)


def test_parse_env_kwargs():
    assert parse_env_kwargs(["decision=mid_stance", "push_std=0.05", "slope_range=[0.01, 0.02]"]
                            ) == {"decision": "mid_stance", "push_std": 0.05,
                                  "slope_range": [0.01, 0.02]}
    with pytest.raises(ValueError, match="--env-kwargs.*'decision' is not KEY=VALUE"):
        parse_env_kwargs(["decision"])
    # rl_zoo3's KEY:VALUE too, split at the first separator (values keep theirs)
    assert parse_env_kwargs(["decision:strike", "slope_course:piecewise:10",
                             "init_heights={toe: null, arch: 0.02}", "push_std:0.05"]) == {
        "decision": "strike", "slope_course": "piecewise:10",
        "init_heights": {"toe": None, "arch": 0.02}, "push_std": 0.05}
    with pytest.raises(ValueError, match="is not KEY=VALUE"):
        parse_env_kwargs([":strike"])


def test_train_cli_at_another_decision_point(tmp_path):
    """A run trained on a variant of the id (here deciding at the heel strike, where the id
    decides at mid-stance) records it, and is evaluated where it was trained to act."""
    run = tmp_path / "strike"
    assert main(["train", "--env", ENV, "--algo", "ars", "--n-timesteps", "100",
                 "--env-kwargs", "decision=strike", "--run-dir", str(run),
                 "--no-progress"]) == 0
    cfg = read_run_config(run)
    assert cfg["hyperparams"]["env_kwargs"] == {"decision": "strike"}
    pol = load_policy(str(run), ENV)
    assert pol.trained_interface == {"decision": "strike"}
    assert policy_env_kwargs(pol, ENV) == {"decision": "strike"}
    env = gym.make(ENV)  # (the id itself decides at mid-stance: not where it was trained)
    env.reset(seed=0)
    with pytest.raises(PolicyError, match="trained to act at decision='strike'"):
        pol.reset(env)


def _refused_train(capsys, run_dir, *args: str) -> str:
    """stderr of ``toe-walker train`` (ars on ENV) with ``args``, which must exit with 2."""
    assert main(["train", "--env", ENV, "--algo", "ars", *args, "--run-dir", str(run_dir),
                 "--no-progress"]) == 2
    return capsys.readouterr().err


def test_train_cli_names_a_bad_env_kwarg(tmp_path, capsys):
    assert "decision must be one of" in _refused_train(
        capsys, tmp_path / "a", "--n-timesteps", "100", "--env-kwargs", "decision=heel")
    assert "no_such_arg" in _refused_train(
        capsys, tmp_path / "b", "--n-timesteps", "100", "--env-kwargs", "no_such_arg=1")
    assert not (tmp_path / "b" / "config.yml").exists()


# --------------------------------------------------------------------------------------
# Residual on the LQR.

SEED = 5   # a slope where the LQR's toe is inside the range (not clipped) on every step


def test_residual_action_zero_is_the_lqr_exactly():
    """Action 0 through the residual env walks exactly as the LQR policy does on the
    plain env: the same actions reach the walker, the same observations come back."""
    plain = gym.make(ENV)
    lqr = LQRPolicy()
    obs, info = plain.reset(seed=SEED)
    lqr.reset(plain)
    res = ResidualEnv(gym.make(ENV), base="lqr")
    r_obs, _ = res.reset(seed=SEED)
    assert np.array_equal(obs, r_obs)
    lqr_actions = []
    for _ in range(20):
        a = lqr.act(obs, info)
        lqr_actions.append(float(a[0]))
        obs, _, term, trunc, info = plain.step(a)
        r_obs, _, r_term, r_trunc, r_info = res.step(np.zeros(1, dtype=np.float32))
        assert np.array_equal(r_info["applied_action"], a)
        assert np.array_equal(r_obs, obs) and (r_term, r_trunc) == (term, trunc)
        if term or trunc:
            break
    # the LQR really acts here (not clipped to an end of the range, not constant)
    assert len(lqr_actions) >= 5 and max(np.abs(lqr_actions)) < 1.0
    assert np.ptp(lqr_actions) > 1e-3


def test_residual_action_is_a_bounded_correction():
    env = ResidualEnv(gym.make(ENV), base="lqr", scale=0.2)
    env.reset(seed=SEED)
    base = env.base_action()
    _, _, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    assert np.array_equal(info["base_action"], base)
    assert info["applied_action"][0] == pytest.approx(np.clip(base[0] + 0.1, -1, 1), abs=1e-6)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))


def test_residual_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match="unknown residual base 'pid'"):
        ResidualEnv(gym.make(ENV), base="pid")
    with pytest.raises(ValueError, match="scale"):
        ResidualEnv(gym.make(ENV), scale=0.0)


class _Zero:
    """An agent whose correction is always 0."""
    name = "zero"

    def reset(self, env):
        pass

    def act(self, obs, info):
        return np.zeros(1, dtype=np.float32)


def test_residual_policy_with_zero_correction_is_the_lqr():
    env = gym.make(ENV)
    lqr, res = LQRPolicy(), ResidualPolicy(_Zero(), make_base("lqr", ENV), 0.2)
    obs, info = env.reset(seed=SEED)
    lqr.reset(env)
    res.reset(env)
    for _ in range(5):
        a = lqr.act(obs, info)
        assert np.array_equal(res.act(obs, info), a)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break


def test_train_residual_lqr_and_evaluate_it(tmp_path):
    run = tmp_path / "res"
    assert main(["train", "--env", ENV, "--algo", "ars", "--n-timesteps", "200",
                 "--residual", "lqr", "--residual-scale", "0.1", "--run-dir", str(run),
                 "--no-progress"]) == 0
    assert read_run_config(run)["residual"] == {"base": "lqr", "scale": 0.1, "runs_root": "runs"}
    # evaluated as the LQR plus the agent's correction, not as absolute heights
    pol = load_policy(str(run), ENV)
    assert isinstance(pol, ResidualPolicy) and pol.scale == 0.1
    assert pol.as_dict()["base"]["kind"] == "lqr"
    env = gym.make(ENV)
    obs, info = env.reset(seed=SEED)
    pol.reset(env)
    base = pol.base.act(obs, info)
    assert np.all(np.abs(pol.act(obs, info) - base) <= 0.1 + 1e-6)


def test_train_residual_on_hand_tuned_heights_reads_them_from_runs_root(tmp_path, monkeypatch):
    # the base's heights are under --runs-root, not under ./runs of the working directory
    root = tmp_path / "elsewhere"
    heights = root / "tune" / ENV / "heights.json"
    heights.parent.mkdir(parents=True)
    # (the committed report's heights; the repo's, not the installed package's)
    shutil.copy(Path(__file__).resolve().parents[2] / "docs" / "compare"
                / "ToeWalkerPlanar-v1-quick" / "hand_tuned_heights.json", heights)
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "res"
    assert main(["train", "--env", ENV, "--algo", "ars", "--n-timesteps", "200",
                 "--residual", "hand-tuned-per-slope", "--runs-root", str(root),
                 "--run-dir", str(run), "--no-progress"]) == 0
    assert read_run_config(run)["residual"]["runs_root"] == str(root)
    assert not (tmp_path / "runs").exists()


def test_train_cli_refuses_a_bad_residual(tmp_path, capsys):
    assert "residual scale" in _refused_train(
        capsys, tmp_path / "r", "--n-timesteps", "100", "--residual", "lqr",
        "--residual-scale", "5")
    # a base that acts at the heel strike only (mpc), on the id that decides at mid-stance:
    # its reset refuses it before a run dir is made (the lqr base serves either decision
    # point)
    root = tmp_path / "root"
    heights = root / "tune" / ENV / "heights.json"
    heights.parent.mkdir(parents=True)
    shutil.copy(Path(__file__).resolve().parents[2] / "docs" / "compare"
                / "ToeWalkerPlanar-v1-quick" / "hand_tuned_heights.json", heights)
    assert "decides at heel strikes" in _refused_train(
        capsys, tmp_path / "m", "--n-timesteps", "100", "--residual", "mpc", "--runs-root",
        str(root))
    assert not (tmp_path / "m" / "config.yml").exists()


# --------------------------------------------------------------------------------------
# rl-zoo3's Optuna path on the shipped files.

@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "ars"])
def test_rl_zoo3_optimize_runs_on_shipped_conf(tmp_path, algo):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", ENV,
           "--gym-packages", "toe_env", "--conf-file", str(hyperparams_path(algo)),
           "-n", "1000", "--optimize", "--n-trials", "2", "--n-jobs", "1",
           "--num-threads", "1", "--log-folder", str(tmp_path), "--seed", "1",
           # one env: a trial is at least one rollout of n_envs x n_steps (up to 2048)
           "--hyperparams", "n_envs:1"]
    res = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=400,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Number of finished trials:  2" in res.stdout
    assert list(tmp_path.rglob("report_*.csv"))


def test_residual_lqr_without_a_gait_is_refused_before_a_run_dir(tmp_path, capsys):
    # the paper's 3D walker (k = 0.5 m) without a toe: no gait family and no gait by
    # continuation, so the LQR has no gait to linearise about (with the toe it has one);
    # decision=strike: ars.yml's 3D entries decide at mid-stance, where the strike LQR is
    # refused for its decision point before its gait is looked for
    assert main(["train", "--env", "ToeWalkerToeOnly-v1", "--algo", "ars", "--residual", "lqr",
                 "--env-kwargs", "init_heights={toe: null, arch: null}", "observation=absolute",
                 "action_mode=absolute", "initial_state=paper", "decision=strike",
                 "--run-dir", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "LQR policy: no controller" in capsys.readouterr().err
    assert not (tmp_path / "r" / "config.yml").exists()


def test_every_budget_trains_every_registered_algorithm():
    """compare --algos offers every registered algorithm: each budget says how long to train
    it (a missing entry was a KeyError after tuning)."""
    from agents.compare import BUDGETS
    from agents.rundir import ALGO_NAMES

    for name, budget in BUDGETS.items():
        assert set(budget["timesteps"]) == set(ALGO_NAMES), name
