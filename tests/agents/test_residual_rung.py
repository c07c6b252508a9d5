"""The residual rung of ``toe-walker compare`` (agents/compare/pipeline.py ``RESIDUAL_RUNGS``): a
residual agent on the fixed heights that walked further on the tuning set's validation
episodes (agents/hand_tuning.py)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from agents.compare import TUNED_FILE, ResidualRung, residual_base, train_agents
from agents.compare import pipeline as compare_mod
from agents.policies.base import PolicyError
from agents.policies.fixed import SlopeScheduledHeights
from agents.policies.registry import load_policy
from agents.policies.residual import ResidualPolicy
from agents.rundir import BASE_FILE, training_seconds
from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"
REPO = Path(__file__).resolve().parents[2]
QUICK_TUNED = REPO / "docs" / "compare" / f"{ENV}-quick" / TUNED_FILE


def _tuned(tmp_path: Path, glob: float, per_bin: list[float],
           validation: tuple[float, list[float]] | None = None) -> Path:
    """The quick report's tuned heights with the tuning-set scores replaced: ``glob`` and
    ``per_bin`` on the fitting episodes, ``validation`` = (global, per-bin means) on the
    validation episodes (None: no validation entry, as in a file from before it)."""
    doc = json.loads(QUICK_TUNED.read_text())
    doc["global"]["mean_steps"] = glob
    assert len(doc["per_slope"]) == len(per_bin)
    for b, m in zip(doc["per_slope"], per_bin, strict=True):
        b["mean_steps"] = m
    doc.pop("validation", None)
    if validation is not None:
        v_glob, v_bins = validation
        doc["validation"] = {"global_mean_steps": v_glob, "per_slope_bin_mean_steps": v_bins,
                             "per_slope_mean_steps": sum(v_bins) / len(v_bins)}
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / TUNED_FILE).write_text(json.dumps(doc))
    return tmp_path


def test_residual_base_is_the_better_heights_on_the_validation_episodes(tmp_path):
    def base(name, *args):
        spec = residual_base(_tuned(tmp_path / name, *args))
        assert spec.startswith(str((tmp_path / name / TUNED_FILE).resolve()))
        return "per-slope" if spec.endswith(":per-slope") else "global"

    # on the fitting episodes the per-slope heights lead (60 > 50, as they do by
    # construction); on the validation episodes the global heights walk further: global
    assert base("a", 50.0, [20, 40, 60, 80, 100], (70.0, [30, 40, 50, 40, 40])) == "global"
    # the other way round: per slope (mean of the bins' validation means 60 > 55)
    assert base("b", 50.0, [50] * 5, (55.0, [20, 40, 60, 80, 100])) == "per-slope"
    # 49 < 50 on the validation episodes (though one bin beats the global mean): global
    assert base("c", 40.0, [60] * 5, (50.0, [5, 10, 20, 80, 130])) == "global"
    # a tie goes to the global heights
    assert base("d", 40.0, [60] * 5, (50.0, [50] * 5)) == "global"


def test_a_heights_file_without_validation_scores_is_named(tmp_path):
    # (a file written before the tuning set had a validation part, e.g. the committed
    # reports' until they are remade)
    out = _tuned(tmp_path, 50.0, [20, 40, 60, 80, 100])
    with pytest.raises(PolicyError, match=f"{out / TUNED_FILE} have no validation scores"
                                          r".*tune them again"):
        residual_base(out)
    # the heights themselves still load, for evaluation
    assert isinstance(load_policy(f"{out / TUNED_FILE}:per-slope", ENV), SlopeScheduledHeights)


def test_a_bad_residual_base_is_a_clear_error_before_any_training(tmp_path):
    runs = tmp_path / "runs"
    with pytest.raises(ValueError, match="unknown residual base 'pid'.*hand-tuned"):
        train_agents(ENV, "tiny", runs_root=runs, progress=False,
                     residual=ResidualRung("ppo", 0.2, base="pid"))
    missing = tmp_path / "nowhere.json"
    with pytest.raises(PolicyError, match=f"{missing} does not exist"):
        train_agents(ENV, "tiny", runs_root=runs, progress=False,
                     residual=ResidualRung("ppo", 0.2, base=f"{missing}:per-slope"))
    assert not (runs / "compare").exists()      # nothing trained


class _Stop(Exception):
    pass


def test_the_rung_is_trained_only_with_its_algorithm(tmp_path, monkeypatch):
    seen = {}

    def stop(*args):
        seen["rung"] = args[-1]
        raise _Stop

    monkeypatch.setattr(compare_mod, "train_agents", stop)
    for algos, wanted in ((("ppo",), True), (("sac",), False)):
        with pytest.raises(_Stop):
            compare_mod.compare(ENV, "tiny", algos=algos, out=tmp_path / "rep",
                                runs_root=tmp_path / "runs", progress=False)
        rung = seen.pop("rung")
        assert (rung is not None) == wanted
        if wanted:
            assert rung.base == residual_base(tmp_path / "rep")
            assert rung.algo == "ppo"


def test_the_rung_in_a_tiny_compare_reloads_and_resumes(tmp_path, capsys):
    runs, out = tmp_path / "runs", tmp_path / "rep"
    argv = ["compare", "--env", ENV, "--budget", "tiny", "--out", str(out),
            "--runs-root", str(runs), "--no-progress", "--workers", "1"]
    assert main(argv) == 0
    capsys.readouterr()
    text = (out / "README.md").read_text()
    base = residual_base(out)
    base_name = "hand-tuned per slope" if base.endswith(":per-slope") else "hand-tuned"
    assert f"| PPO residual on {base_name} (1 seed) | 1 |" in text
    assert "| PPO residual seed 0 (2048 steps) |" in text
    assert "| PPO (1 seed) | 1 |" in text                 # the plain PPO rung stays
    doc = json.loads((out / "summary.json").read_text())
    meta = [m for m in doc["policies"] if m["kind"] == "residual"]
    assert len(meta) == 1 and meta[0]["seed"] == 0 and meta[0]["scale"] == 0.2
    rd = runs / "compare" / f"{ENV}-tiny" / "ppo_residual_seed0"
    # (named relative to the runs root: RUNS stands for --runs-root)
    assert meta[0]["agent"]["run_dir"] == f"RUNS/compare/{ENV}-tiny/ppo_residual_seed0"

    # the run dir reloads by itself: its copy of the base heights, not the report's file
    shutil.move(out / TUNED_FILE, tmp_path / "tuned.json")
    pol = load_policy(str(rd), ENV)
    # (trained on the id's own decision point: nothing to apply)
    assert isinstance(pol, ResidualPolicy) and pol.agent.trained_interface == {}
    assert pol.base.as_dict() == load_policy(
        f"{tmp_path / 'tuned.json'}{':per-slope' if base_name != 'hand-tuned' else ''}",
        ENV).as_dict()
    assert isinstance(pol.base, SlopeScheduledHeights) == (base_name != "hand-tuned")
    assert (rd / BASE_FILE).exists()
    shutil.move(tmp_path / "tuned.json", out / TUNED_FILE)

    # cut the residual run off: resumed, the plain run reused
    (rd / "model.zip").unlink()
    (rd / "state.json").write_text(json.dumps({"num_timesteps": 0, "complete": False}))
    assert main(argv) == 0
    log = capsys.readouterr().err          # (a training job's messages go to stderr)
    assert "resuming the cut-off PPO residual seed 0 run" in log
    assert "reusing the complete PPO seed 0 run" in log
    assert (rd / "model.zip").exists()
    # the same again: reused
    assert main(argv) == 0
    assert "reusing the complete PPO residual seed 0 run" in capsys.readouterr().err
    # the report's time line names the reused runs once, in one note, each with the
    # training time its run dir records (the residual run's was lost with its state.json)
    time_line = (out / "README.md").read_text().split("## Time\n\n")[1].splitlines()[0]
    plain = training_seconds(rd.parent / "ppo_seed0")
    assert plain is not None and training_seconds(rd) is None
    assert time_line.endswith(" (reused complete runs of this budget, their training time "
                              f"not included; they trained earlier in: ppo_seed0 {plain:.0f} "
                              "s, ppo_residual_seed0 unknown (not recorded in its run dir))"), \
        time_line
    # other base heights (a retuned report): not the same run, so not reused
    from agents.compare.pipeline import RESIDUAL_RUNGS, _same_residual
    from agents.rundir import read_run_config

    rung = RESIDUAL_RUNGS[ENV]
    cfg = read_run_config(rd)["residual"]
    assert _same_residual(rd, cfg, ResidualRung(rung.algo, rung.scale, base))
    tuned = json.loads((out / TUNED_FILE).read_text())
    for b in tuned["per_slope"]:
        b["toe"] = 0.03
    tuned["global"]["toe"] = 0.03
    (out / TUNED_FILE).write_text(json.dumps(tuned))
    assert not _same_residual(rd, cfg, ResidualRung(rung.algo, rung.scale, base))
    assert not _same_residual(rd, cfg, ResidualRung(rung.algo, 0.1,
                                                    residual_base(out)))


def test_the_treadmill_rung_corrects_the_walkers_own_tuned_pins_and_reuse_compares_the_name(
        tmp_path):
    """The treadmill's rung has a named base (the tuned pins), which the comparison keeps
    (no tuning file stands for it), and a run is the rung's only with the same base name and
    scale."""
    from agents.compare.pipeline import RESIDUAL_RUNGS, _same_residual

    rung = RESIDUAL_RUNGS["TreadmillWalker-v1"]
    assert (rung.algo, rung.base) == ("ppo", "tuned-pins") and 0 < rung.scale <= 0.2
    cfg = {"base": "tuned-pins", "scale": rung.scale, "runs_root": str(tmp_path)}
    assert _same_residual(tmp_path, cfg, rung)
    assert not _same_residual(tmp_path, {**cfg, "scale": 0.2}, rung)
    assert not _same_residual(tmp_path, {**cfg, "base": "paper"}, rung)
    assert not _same_residual(tmp_path, None, rung)


def test_the_oracle_lqr_is_on_the_ladder_only_where_the_task_draws_the_walkers_errors():
    from agents.compare.pipeline import draws_walker_errors
    from toe_env.tasks import TASKS

    drawn = {t.id for t in TASKS if draws_walker_errors(t.id)}
    assert drawn == {"ToeWalkerRobust-v1"}
