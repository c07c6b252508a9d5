"""A run's training time is recorded in its run dir (state.json), summed over its resumes,
and a comparison that reuses the run reports it (planar env, tiny runs)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from agents.compare import BUDGETS, TrainJob, report, train_one
from agents.compare.report import reused_note
from agents.rundir import training_seconds
from agents.train import resume

ENV = "ToeWalkerPlanar-v1"
REPORT = Path(__file__).resolve().parents[2] / "docs" / "compare" / "ToeWalkerPlanar-v1-quick"


def test_a_run_records_its_training_time_and_a_reuse_reads_it(tmp_path):
    rd = tmp_path / "ppo_seed0"
    n = BUDGETS["tiny"]["timesteps"]["ppo"]
    job = TrainJob(ENV, "ppo", 0, rd, n, progress=False, fresh=False)
    first = train_one(job)
    assert not first.reused
    recorded = json.loads((rd / "state.json").read_text())["train_seconds"]
    # the training itself: within what the job took, to the 0.1 s state.json keeps
    assert first.train_seconds == recorded and 0 < recorded <= first.seconds + 0.05
    again = train_one(job)
    assert again.reused and again.train_seconds == recorded
    assert again.seconds < recorded            # not trained again

    # a resume adds its own time (here one that only writes the final files again)
    (rd / "model.zip").unlink()
    res = resume(rd, progress=False)
    total = training_seconds(rd)
    assert total is not None and total == pytest.approx(recorded + res.seconds, abs=0.2)
    assert total >= recorded

    # a run cut off before it recorded its state: its time is not known, nor after a resume
    (rd / "state.json").unlink()
    (rd / "model.zip").unlink()
    assert training_seconds(rd) is None
    resume(rd, progress=False)
    assert json.loads((rd / "state.json").read_text()) == {
        "num_timesteps": n, "complete": True, "train_seconds": None}
    assert training_seconds(rd) is None


def test_the_note_gives_each_reused_runs_own_training_time():
    assert reused_note({}) == ""
    assert reused_note({"ppo_seed0": 811.96, "ars_seed0": 90.0}) == (
        " (reused complete runs of this budget, their training time not included; they "
        "trained earlier in: ppo_seed0 812 s, ars_seed0 90 s, 902 s in all)")
    assert reused_note({"ppo_seed0": 811.96, "ppo_seed1": None}) == (
        " (reused complete runs of this budget, their training time not included; they "
        "trained earlier in: ppo_seed0 812 s, ppo_seed1 unknown (not recorded in its run "
        "dir))")


def test_the_report_time_line_names_the_reused_runs_time(tmp_path):
    out = tmp_path / "report"
    shutil.copytree(REPORT, out)
    # as if of the tiny budget: its fewer bootstrap replications take seconds, not a minute
    summary = json.loads((out / "summary.json").read_text())
    (out / "summary.json").write_text(json.dumps({**summary, "budget": "tiny"}))
    timings = {"tune": 4.2, "train": 0.4, "evaluate": 26.0, "total": 30.6}

    def time_line() -> str:
        return (out / "README.md").read_text().split("## Time\n\n")[1].splitlines()[0]

    report(out, timings, reused={"ppo_seed0": 700.0, "ppo_seed1": None})
    assert time_line() == ("tune 4 s, train 0 s, evaluate 26 s, total 31 s (reused complete "
                           "runs of this budget, their training time not included; they "
                           "trained earlier in: ppo_seed0 700 s, ppo_seed1 unknown (not "
                           "recorded in its run dir))")
    report(out, timings)  # nothing reused: the line of the committed reports
    assert time_line() == "tune 4 s, train 0 s, evaluate 26 s, total 31 s"
