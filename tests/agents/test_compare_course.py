"""``toe-walker compare --course``: every policy on the held-out slope course."""

from __future__ import annotations

import json

from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"


def test_compare_on_the_course_tiny(tmp_path, capsys):
    runs = tmp_path / "runs"
    assert main(["compare", "--env", ENV, "--budget", "tiny", "--course",
                 "--runs-root", str(runs), "--no-progress"]) == 0
    out = runs / "compare" / f"{ENV}-tiny" / "report-course"  # the course's default folder
    doc = json.loads((out / "summary.json").read_text())
    cset = doc["condition_set"]
    from agents.conditions import evaluation_set

    assert cset["name"] == "course" and cset["env_id"] == "ToeWalkerPlanarCourse-v1"
    assert cset["env_kwargs"] == {}  # the course id's own task
    # the held-out course's episodes: the held-out set's seeds and start slopes
    plain = evaluation_set(ENV, n_per_bin=len(cset["conditions"]) // 5)
    assert [c["seed"] for c in cset["conditions"]] == [c.seed for c in plain.conditions]
    text = (out / "README.md").read_text()
    assert text.splitlines()[0].endswith("(tiny budget, held-out slope course)")
    assert "Held-out course:" in text
    assert "| PPO" in text and "## Verdict" in text
    assert f"report: {out}/README.md" in capsys.readouterr().out
    # the committed kind of file names no folder of the machine that made it: run dirs
    # relative to the runs root
    assert str(tmp_path) not in (out / "summary.json").read_text()
    runs_of = {f"RUNS/compare/{ENV}-tiny/{name}" for name in ("ppo_seed0", "ppo_residual_seed0")}
    assert set(doc["run_dirs"].values()) == runs_of
    assert {m["run_dir"] for m in doc["policies"] if "run_dir" in m} | \
        {m["agent"]["run_dir"] for m in doc["policies"] if "agent" in m} == runs_of


def test_compare_refuses_a_course_on_an_id_without_one(tmp_path, capsys):
    """The 3D ids take no slope course: a one-line error naming --course, before any
    tuning or training writes a file."""
    runs = tmp_path / "runs"
    assert main(["compare", "--env", "ToeWalker-v1", "--budget", "tiny", "--course",
                 "--runs-root", str(runs), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "error: --course" in err and "ToeWalker-v1" in err and ENV in err
    assert not runs.exists() or not any(p.is_file() for p in runs.rglob("*"))
