"""Tests of the agents package on tiny budgets (planar env: fast episodes)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents import conditions as C
from agents import evaluate as E
from agents.policies.base import PolicyError
from agents.policies.fixed import FixedHeights
from agents.policies.registry import load_policy
from agents.policies.sb3 import SB3Policy
from agents.rundir import RunDirError, latest_checkpoint
from agents.train import load_hyperparams, resume, train
from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"


def test_condition_sets_are_disjoint():
    ev = C.evaluation_set(ENV, n_per_bin=5)
    tu = C.tuning_set(ENV, n_per_bin=4)
    assert {c.seed for c in ev.conditions}.isdisjoint({c.seed for c in tu.conditions})
    assert {c.slope for c in ev.conditions}.isdisjoint({c.slope for c in tu.conditions})
    lo, hi = C.slope_range(ENV)
    assert all(lo <= c.slope <= hi for c in ev.conditions + tu.conditions)
    # Extending the set keeps the episodes already in it.
    assert set(ev.conditions) <= set(C.evaluation_set(ENV, n_per_bin=8).conditions)
    with pytest.raises(ValueError, match="overlaps the evaluation seed range"):
        C.check_training_seed(C.EVAL_SEED_BASE + 3)


def test_unknown_env_id_is_named():
    with pytest.raises(ValueError, match="unknown env id 'Nope-v0'"):
        C.evaluation_set("Nope-v0")
    with pytest.raises(ValueError, match="did you mean 'ToeWalkerPlanar-v1'"):
        E.make_env("ToeWalkerPlanr-v0")
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--env", "Nope-v0", "--policy", "none"])
    assert exc.value.code == 2


def test_bootstrap_is_seeded():
    x = np.arange(30.0)
    assert E.bootstrap_ci(x) == E.bootstrap_ci(x)
    lo, hi = E.bootstrap_ci(x)
    assert lo < x.mean() < hi


@pytest.mark.slow
def test_evaluator_is_deterministic():
    cset = C.evaluation_set(ENV, n_per_bin=2)
    pol = FixedHeights(0.025)
    a = E.summarise(E.run_policy(ENV, pol, cset), cset)
    b = E.summarise(E.run_policy(ENV, FixedHeights(0.025), cset), cset)
    assert a == b


def test_touch_shares_count_the_steps_taken_falls_included():
    """The share of env steps in which each pin touched: a fallen episode's last step is a
    step taken (its contacts were counted), a step-limit one's steps are all completed."""
    def ep(steps, ending, toe, arch):
        return E.Episode(policy="p", slope=0.0, seed=0, bin=0, steps=steps,
                         reached_limit=ending == "step_limit", ending=ending, speed=0.0,
                         energy_per_step=0.0, mean_toe=0.0, mean_arch=0.0,
                         toe_contacts=toe, arch_contacts=arch)
    g = E.summarise_group([ep(9, "hip_low", 5, 0), ep(10, "step_limit", 2, 1)])
    assert g["env_steps"] == 20
    assert g["toe_touch_share"] == pytest.approx(7 / 20)
    assert g["arch_touch_share"] == pytest.approx(1 / 20)
    table = E.format_table([{"policy": "p", "condition": "all", **g}])
    assert "| 35 % | 5 % |" in table


def test_fixed_heights_equals_manual_rollout():
    cset = C.evaluation_set(ENV, n_per_bin=2)
    toe = 0.03
    eps = E.run_policy(ENV, FixedHeights(toe), cset)
    env = gym.make(ENV, **cset.env_kwargs)
    lo, hi = env.unwrapped.plant.params.toe_height_range()
    action = np.array([2 * (toe - lo) / (hi - lo) - 1], dtype=np.float32)
    for c, ep in zip(cset.conditions, eps, strict=True):
        env.reset(seed=c.seed, options={"slope": c.slope})
        steps, lengths = 0, []
        while True:
            _, _, term, trunc, info = env.step(action)
            if term:
                ending = info["fall_reason"]
                break
            steps += 1
            lengths.append(info["speed"])
            if trunc:
                ending = "step_limit"
                break
        assert (steps, ending) == (ep.steps, ep.ending)
        if lengths:
            assert ep.speed == pytest.approx(np.mean(lengths))
        assert ep.mean_toe == pytest.approx(toe, abs=1e-9) or steps == 0


def test_tune_and_evaluate_commands(tmp_path):
    out = tmp_path / "heights.json"
    assert main(["tune-heights", "--env", ENV, "--out", str(out), "--n-coarse", "3",
                 "--n-fine", "2", "--n-per-bin", "1", "--no-progress"]) == 0
    doc = json.loads(out.read_text())
    assert doc["kind"] == "hand_tuned_heights" and len(doc["per_slope"]) == C.N_SLOPE_BINS
    ev = tmp_path / "eval"
    assert main(["evaluate", "--env", ENV, "--policy", "none", "--policy", "paper",
                 "--policy", str(out), "--policy", f"{out}:per-slope", "--n-per-bin", "1",
                 "--out", str(ev), "--no-progress"]) == 0
    summary = json.loads((ev / "summary.json").read_text())["summary"]
    assert {r["policy"] for r in summary} == {"no toe", "paper toe", "hand-tuned",
                                              "hand-tuned per slope"}
    assert (ev / "summary.csv").exists() and (ev / "episodes.csv").exists()


def test_bad_policy_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PolicyError, match="not valid JSON"):
        load_policy(str(bad), ENV)
    bad.write_text(json.dumps({"kind": "other"}))
    with pytest.raises(PolicyError, match="not a tune-heights file"):
        load_policy(str(bad), ENV)
    with pytest.raises(PolicyError, match="does not exist"):
        load_policy(str(tmp_path / "missing.json"), ENV)
    with pytest.raises(PolicyError, match="no hand-tuned heights"):
        load_policy("hand-tuned", ENV, runs_root=tmp_path)


def test_unknown_algo_and_missing_run_dir(tmp_path):
    with pytest.raises(ValueError, match="unknown algo 'dqn'"):
        train(ENV, "dqn", run_dir=tmp_path / "x")
    with pytest.raises(SystemExit) as exc:
        main(["train", "--env", ENV, "--algo", "dqn"])
    assert exc.value.code == 2
    with pytest.raises(RunDirError, match="does not exist"):
        resume(tmp_path / "nowhere")
    assert main(["train", "--resume", str(tmp_path / "nowhere")]) == 2
    with pytest.raises(KeyError, match="no hyperparameters"):
        load_hyperparams("ppo", ENV, conf_file=_write(tmp_path / "c.yml", "Other-v0: {}\n"))


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_train_resume_same_timesteps_and_checkpoints_load(tmp_path):
    kw = {"n_timesteps": 2048, "n_envs": 2, "checkpoint_freq": 512, "progress": False}
    full = train(ENV, "ppo", run_dir=tmp_path / "full", **kw)
    cut = train(ENV, "ppo", run_dir=tmp_path / "cut", **kw)
    # Simulate a run cut off after its 1024-step checkpoint.
    ck = tmp_path / "cut" / "checkpoints"
    for f in list(ck.iterdir()):
        n = int(f.stem.split("_")[-2])
        if n > 1024:
            f.unlink()
    for name in ("model.zip", "vecnormalize.pkl", "state.json"):
        (tmp_path / "cut" / name).unlink()
    assert latest_checkpoint(tmp_path / "cut")["num_timesteps"] == 1024
    assert main(["train", "--resume", str(tmp_path / "cut"), "--no-progress"]) == 0
    state = json.loads((tmp_path / "cut" / "state.json").read_text())
    # (its state.json deleted with the cut: the first start's time is not known)
    assert state == {"num_timesteps": full.num_timesteps, "complete": True,
                     "train_seconds": None}
    assert cut.num_timesteps == full.num_timesteps == 2048
    run = tmp_path / "cut"
    for name in ("config.yml", "command.txt", "versions.json", "model.zip", "vecnormalize.pkl"):
        assert (run / name).exists(), name
    assert len((run / "command.txt").read_text().splitlines()) == 2
    # Every checkpoint loads, with its VecNormalize stats, and acts.
    cset = C.evaluation_set(ENV, n_per_bin=1)
    for f in sorted(ck.glob("model_*_steps.zip")):
        pol = SB3Policy(run, checkpoint=f)
        assert pol.vec_normalize is not None and not pol.vec_normalize.training
        E.run_policy(ENV, pol, cset)
    # The final policy through the CLI.
    assert main(["evaluate", "--env", ENV, "--policy", str(run), "--n-per-bin", "1",
                 "--out", str(tmp_path / "ev"), "--no-progress"]) == 0
    with pytest.raises(PolicyError, match="trained on"):
        load_policy(str(run), "ToeWalker-v1")


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_train(tmp_path, algo):
    res = train(ENV, algo, run_dir=tmp_path / algo, n_timesteps=300, checkpoint_freq=100,
                progress=False, extra_env_kwargs=None)
    assert res.num_timesteps >= 300
    assert list((tmp_path / algo / "checkpoints").glob("replay_buffer_*_steps.pkl"))


def test_compare_tiny(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["compare", "--env", ENV, "--budget", "tiny", "--out", str(out),
                 "--runs-root", str(tmp_path / "runs"), "--no-progress", "--json"]) == 0
    # --json: exactly one JSON document on stdout, without bare NaN
    res = json.loads(capsys.readouterr().out,
                     parse_constant=lambda c: pytest.fail(f"bare {c} in --json output"))
    assert res["out"] == str(out) and "Goal" in res["verdict"]
    for name in ("README.md", "summary.csv", "summary.json", "steps_vs_slope.png",
                 "example_trajectories.png", "hand_tuned_heights.json"):
        assert (out / name).exists(), name
    text = (out / "README.md").read_text()
    assert "| PPO" in text and "hand-tuned" in text and "## Verdict" in text
    # the report stage alone, from the files the other stages left in the folder
    from agents.compare import report

    (out / "README.md").unlink()
    (out / "steps_vs_slope.png").unlink()
    rep = report(out)
    assert (out / "README.md").exists() and (out / "steps_vs_slope.png").exists()
    assert "| PPO" in rep.table and "Goal" in rep.verdict and rep.verdict in text


def test_compare_reuses_a_complete_run_and_resumes_a_cut_one(tmp_path, capsys):
    """Nothing is lost when a comparison is cut off: its finished training is reused and a
    cut-off run is resumed from its checkpoint."""
    import json

    from agents.compare import BUDGETS
    from agents.compare.pipeline import _train_or_reuse

    rd = tmp_path / "ppo_seed0"
    n = BUDGETS["tiny"]["timesteps"]["ppo"]
    first, reused = _train_or_reuse(ENV, "ppo", rd, n, 0, False, fresh=False)
    assert not reused
    assert first.num_timesteps >= n
    model_time = (rd / "model.zip").stat().st_mtime_ns
    again, reused = _train_or_reuse(ENV, "ppo", rd, n, 0, False, fresh=False)
    assert reused
    assert "reusing" in capsys.readouterr().out
    assert again.num_timesteps == first.num_timesteps
    assert (rd / "model.zip").stat().st_mtime_ns == model_time   # not retrained
    # cut the run off: no final model, state not complete -> resumed to the same total
    (rd / "model.zip").unlink()
    (rd / "state.json").write_text(json.dumps({"num_timesteps": 0, "complete": False}))
    resumed, reused = _train_or_reuse(ENV, "ppo", rd, n, 0, False, fresh=False)
    assert not reused
    assert "resuming" in capsys.readouterr().out
    assert resumed.num_timesteps == first.num_timesteps and (rd / "model.zip").exists()
    # a different budget is trained afresh
    other, reused = _train_or_reuse(ENV, "ppo", rd, 2 * n, 0, False, fresh=False)
    assert not reused
    assert "training PPO" in capsys.readouterr().out and other.num_timesteps >= 2 * n


@pytest.mark.slow
def test_rl_zoo3_trains_with_shipped_conf(tmp_path):
    from agents.train import hyperparams_path

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV,
           "--gym-packages", "toe_env", "--conf-file", str(hyperparams_path("ppo")),
           "--n-timesteps", "1024", "--log-folder", str(tmp_path), "--eval-freq", "-1",
           "--seed", "1"]
    res = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=170,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-2000:]
    assert list(tmp_path.rglob(f"{ENV}.zip"))


@pytest.mark.parametrize("env_id", ["ToeWalker-v1", "ToeWalkerPlanar-v1", "TreadmillWalker-v1"])
def test_fixed_heights_map_to_the_envs_own_ranges(env_id):
    """A fixed-height policy's action lands on the heights it asked for, on every env
    (the 3D and treadmill ids in their absolute action form here; the relative one
    below)."""
    import gymnasium as gym

    from agents.policies.fixed import FixedHeights

    env = gym.make(env_id, **({"action_mode": "absolute"} if env_id != "ToeWalkerPlanar-v1"
                              else {}))
    try:
        env.reset(seed=0)
        (tlo, thi), arch_r = env.unwrapped.interface.height_ranges()
        toe = tlo + 0.3 * (thi - tlo)
        arch = None if arch_r is None else arch_r[0] + 0.6 * (arch_r[1] - arch_r[0])
        pol = FixedHeights(toe, arch)
        pol.reset(env)
        a = pol.act(None, {})
        assert a.shape == env.action_space.shape
        assert a[0] == pytest.approx(2 * 0.3 - 1, abs=1e-6)
        if arch_r is not None:
            assert a[1] == pytest.approx(2 * 0.6 - 1, abs=1e-6)
    finally:
        env.close()


def test_fixed_heights_land_under_the_relative_action():
    """On the 3D ids' relative action, a fixed-height policy's action is the correction
    that lands on its heights (the env's own inverse map)."""
    import gymnasium as gym

    from agents.policies.fixed import FixedHeights

    env = gym.make("ToeWalker-v1", push_prob=0.0)
    plant, interface = env.unwrapped.plant, env.unwrapped.interface
    assert interface.action_mode == "relative"
    env.reset(seed=0)
    toe, arch = plant.nominal_heights.toe + 0.003, plant.nominal_heights.arch - 0.002
    pol = FixedHeights(toe, arch)
    pol.reset(env)
    a = pol.act(None, {})
    np.testing.assert_allclose(a, [0.003 / interface.relative_range,
                                   -0.002 / interface.relative_range],
                               atol=1e-6)
    _, _, term, _, info = env.step(a)
    assert not term
    assert info["toe_height"] == pytest.approx(toe, abs=1e-9)
    assert info["arch_height"] == pytest.approx(arch, abs=1e-9)


def test_fixed_heights_land_under_the_treadmills_relative_action():
    """The same on the treadmill id, whose action is relative to the tuned pins: the
    swing foot's pins are held at the policy's heights from its next landing."""
    import gymnasium as gym

    from agents.policies.fixed import FixedHeights

    env = gym.make("TreadmillWalker-v1", lateral_push_std=0.0)
    interface = env.unwrapped.interface
    assert interface.action_mode == "relative"
    env.reset(seed=0)
    pol = FixedHeights(0.0016, 0.0006)
    pol.reset(env)
    a = pol.act(None, {})
    np.testing.assert_allclose(interface.heights_from_action(a), [0.0016, 0.0006], atol=1e-8)
    for _ in range(2):  # the foot set at the first step is the stance foot after the second
        _, _, term, _, info = env.step(a)
        assert not term
    assert info["toe_height"] == pytest.approx(0.0016, abs=2e-4)
    assert info["arch_height"] == pytest.approx(0.0006, abs=2e-4)
    env.close()


def test_versions_record_the_compiled_stack():
    """Runs and reports record what the compiled physics was built with: another numba or
    LLVM can round the last bits differently, and training amplifies that."""
    import llvmlite
    import numba
    import scipy

    from agents.rundir import versions

    v = versions()
    assert (v["numba"], v["llvmlite"], v["scipy"]) == (numba.__version__, llvmlite.__version__,
                                                       scipy.__version__)
    assert v["git_dirty"] in (True, False, None)


def test_lqr_walks_twice_as_far_as_the_paper_toe_on_the_3d_task():
    """The LQR about the env's own 3D gait family (strike decision) walks at least twice
    as far as the fixed paper toe from the same starts (the held-out disturbances)."""
    import gymnasium as gym

    from agents.policies.lqr import LQRPolicy

    env = gym.make("ToeWalkerToeOnly-v1")
    lqr = LQRPolicy()

    def walk(policy, seed):
        obs, info = env.reset(seed=seed)
        if policy is not None:
            policy.reset(env)
        for n in range(300):
            a = np.zeros(1, np.float32) if policy is None else policy.act(obs, info)
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                return n
        return 300

    paper = [walk(None, s) for s in range(6)]
    ctrl = [walk(lqr, s) for s in range(6)]
    assert lqr.controller.closed_loop_multipliers()[0].__abs__() < 1.0
    assert np.mean(ctrl) >= 2 * np.mean(paper) > 0


def test_only_retracted_pins_say_how_the_env_is_built():
    """Policies do not build their env: the evaluator's extra env arguments are {} for
    every policy but fixed heights with a retracted pin on the analytic envs (no toe), which
    no action can set; the paper's toe sets the arch to the top of its travel instead and
    runs on the id's own walker; a residual agent on such a base trains and is evaluated on
    the task's own walker."""
    from agents.policies.fixed import no_toe_policy, paper_policy
    from agents.policies.lqr import LQRPolicy
    from agents.policies.residual import ResidualPolicy

    class Zero:
        name = "zero"

        def reset(self, env):
            pass

        def act(self, obs, info):
            return np.zeros(1, dtype=np.float32)

    assert E.policy_env_kwargs(no_toe_policy(), "ToeWalkerPlanar-v1") == {
        "retracted": ("toe", "arch")}
    assert E.policy_env_kwargs(FixedHeights(0.01, None), "ToeWalker-v1") == {
        "retracted": ("arch",)}
    assert E.policy_env_kwargs(paper_policy(), "ToeWalker-v1") == {}
    assert E.policy_env_kwargs(no_toe_policy(), "TreadmillWalker-v1") == {}
    for pol in (FixedHeights(0.02, 0.01), LQRPolicy(),
                ResidualPolicy(Zero(), no_toe_policy(), 0.2)):
        assert E.policy_env_kwargs(pol, "ToeWalkerPlanar-v1") == {}, pol.name
