"""The headroom measurement's pieces (agents/sim_planner.py, toe_env/bullet/disturbance.py):
fixed pins map to the env's actions, the summary pairs runs on their common seeds, the
disturbance law checks its arguments and draws the same numbers from the same seed, and
the task env is built from its spec."""

import json

import numpy as np
import pytest

from agents.sim_planner import FixedPins, SimPlanner, make_task_env, summarise
from toe_env.bullet import snapshot
from toe_env.bullet.disturbance import DisturbanceLaw
from toe_env.tasks import task


def test_fixed_pins_land_on_flush_and_retracted_and_the_task_env_has_its_limit():
    env = make_task_env("TreadmillWalker-v1")
    try:
        assert env.spec.max_episode_steps == task("TreadmillWalker-v1").max_episode_steps
        assert env.unwrapped.plant.ranges["launch"] == 0.05
        flush, none = FixedPins(0.0, 0.0, "flush"), FixedPins(None, None, "no toe")
        for p in (flush, none):
            p.reset(env)
        h = env.unwrapped.interface.heights_from_action
        np.testing.assert_allclose(h(flush.act(None, None)), [0.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(h(none.act(None, None)), env.unwrapped.plant.travel,
                                   atol=1e-9)
    finally:
        env.close()


def test_summarise_pairs_runs_on_their_common_seeds(tmp_path):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    a.write_text("".join(json.dumps({"seed": s, "steps": n}) + "\n"
                         for s, n in ((1, 10), (2, 20), (3, 30))))
    b.write_text("".join(json.dumps({"seed": s, "steps": n}) + "\n"
                         for s, n in ((2, 40), (3, 60), (4, 1))))
    lines = summarise([str(a), str(b)])
    assert lines[0].startswith("2 common seeds (2..3)")
    assert "mean 25.0" in lines[1] and "mean 50.0" in lines[2]
    assert "ratio to the first 2.00 [2.00, 2.00]" in lines[2]


def test_disturbance_law_checks_its_arguments_and_repeats_its_draws():
    with pytest.raises(ValueError, match="kind"):
        DisturbanceLaw("shove", 0.1)
    with pytest.raises(ValueError, match="prob"):
        DisturbanceLaw("push_y", 0.1, prob=1.5)
    law = DisturbanceLaw("push_y", 0.03, prob=0.5)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng((7, 1))
        runs.append([law.draw(rng) for _ in range(20)])
    assert runs[0] == runs[1]
    assert any(v is None for v in runs[0]) and any(v is not None for v in runs[0])


def test_the_task_planner_meets_the_tasks_pushes_with_draws_seeded_by_the_episode():
    from agents.sim_planner import task_planner

    planner = task_planner("TreadmillWalker-v1")
    assert planner.law == DisturbanceLaw("push_y", 0.03)
    assert planner.candidates[0] == (0.0008, 0.0)  # the tuned pins first: ties keep them
    env = make_task_env("TreadmillWalker-v1")
    try:
        seeds = []
        for s in (1_000_000, 1_000_000, 1_000_001):
            env.reset(seed=s)
            planner.reset(env)
            seeds.append(planner.seed)
        assert seeds[0] == seeds[1] != seeds[2]
    finally:
        env.close()


def test_the_treadmill_ladder_has_the_tuned_pins_and_the_planner(tmp_path):
    import shutil
    from pathlib import Path

    from agents.compare.budgets import TUNED_FILE
    from agents.compare.pipeline import lineup
    from agents.conditions import evaluation_set
    from agents.policies.base import PolicyError
    from agents.policies.registry import load_policy

    shutil.copy(Path(__file__).resolve().parents[2] / "docs/compare/TreadmillWalker-v0-quick"
                / TUNED_FILE, tmp_path / TUNED_FILE)
    cset = evaluation_set("TreadmillWalker-v1", n_per_bin=1)
    names = [p.name for _, p in lineup("TreadmillWalker-v1", tmp_path, {}, cset)]
    assert names == ["no toe", "paper toe", "tuned pins", "hand-tuned", "sim planner"]
    for spec in ("tuned-pins", "sim-planner"):  # treadmill ids only, said by name
        with pytest.raises(PolicyError, match=spec):
            load_policy(spec, "ToeWalker-v1")


def test_planner_samples_need_a_law_and_a_positive_count():
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="samples must be an integer"):
            SimPlanner(samples=bad, law=DisturbanceLaw("push_y", 0.03))
    with pytest.raises(ValueError, match="needs a disturbance law"):
        SimPlanner(samples=2)


def test_a_candidates_score_is_the_mean_over_its_sampled_rollouts():
    """Each of ``samples`` rollouts meets its own draws; the score is their mean, and the
    first sample's draws are those a one-sample planner meets (same seed, same decision)."""
    law = DisturbanceLaw("push_y", 0.05)
    env = make_task_env("TreadmillWalker-v1")
    try:
        scores = {}
        for k in (1, 3):
            env.reset(seed=1_000_000)
            planner = SimPlanner(toe=(0.0008,), arch=(0.0,), horizon=2, law=law, seed=5,
                                 samples=k, continuation=(0.0008, 0.0))
            planner.reset(env)
            planner.act(None, {})
            assert planner.rollout_steps <= 2 * k
            scores[k] = planner.last_scores[0]
        rng = np.random.default_rng((5, 0))
        draws = [[law.draw(rng) for _ in range(2)] for _ in range(3)]
        env.reset(seed=1_000_000)
        planner = SimPlanner(toe=(0.0008,), arch=(0.0,), horizon=2, law=law, seed=5,
                             continuation=(0.0008, 0.0))
        planner.reset(env)
        planner.act(None, {})  # (sets the continuation heights as the env maps them)
        walk = env.unwrapped.plant.walk
        one = []
        for d in draws:
            snap = snapshot.save(walk)
            one.append(planner.score(walk, (0.0008, 0.0), d))
            snapshot.restore(walk, snap)
            snapshot.discard(walk, snap)
    finally:
        env.close()
    # (approx: the manual rollouts start from restored worlds, whose contact caches differ
    # from the original's by about 1e-5: toe_env/bullet/snapshot.py)
    assert len({s[1] for s in one}) > 1  # the samples met different pushes
    assert scores[1] == pytest.approx(one[0], rel=1e-3, abs=1e-3)
    assert scores[3] == pytest.approx((np.mean([s[0] for s in one]),
                                       np.mean([s[1] for s in one])), rel=1e-3, abs=1e-3)
