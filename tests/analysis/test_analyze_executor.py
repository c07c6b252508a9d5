"""``analyze_grid`` and ``toe-walker analyze`` run their independent jobs (the multi-start
searches, the basin estimates) on an executor (toe_env.executor): the same arguments give
the same maps in this process, in local worker processes and on Ray."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from typing import Any

import pytest

from toe_env.analytic.analysis import analyze_grid
from toe_env.executor import SerialExecutor

#: A small 3D grid with gaits and gaps, arches and the basin estimate (a few seconds).
GRID: dict[str, Any] = dict(model="3d", slopes=[math.radians(d) for d in (1.0, 2.0, 3.0)],
            toes=[None, 0.00894], arches=[None, 0.001], n_starts=16, seed=3, basin_trials=2,
            basin_steps=10, basin_sizes=[1e-6, 1e-3], progress=False)


def _maps(rows) -> list[str]:
    """The rows as JSON text (NaN where no gait: equal to itself as text)."""
    return [json.dumps(asdict(r), sort_keys=True) for r in rows]


@pytest.fixture(scope="module")
def serial_maps() -> list[str]:
    return _maps(analyze_grid(**GRID, executor=SerialExecutor()))


def test_the_grid_has_gaits_gaps_and_basins(serial_maps):
    rows = [json.loads(r) for r in serial_maps]
    assert 0 < sum(r["found"] for r in rows) < len(rows)
    assert all(r["basin"] is not None and not math.isnan(r["basin"])
               for r in rows if r["found"])


def test_independent_jobs_go_through_the_executor(serial_maps):
    class Counting(SerialExecutor):
        maps: list = []

        def map(self, fn, jobs, **kw):
            jobs = list(jobs)
            self.maps.append((fn.__name__, len(jobs)))
            return super().map(fn, jobs, **kw)

    ex = Counting()
    assert _maps(analyze_grid(**GRID, executor=ex)) == serial_maps
    n_found = sum(json.loads(r)["found"] for r in serial_maps)
    # one multi-start job per (slope, toe), one basin job per row with a gait
    assert ex.maps == [("_start_gaits", 3 * 2), ("_basin", n_found)]


@pytest.mark.slow
def test_parallel_executors_give_the_same_maps(serial_maps, parallel_executor):
    assert _maps(analyze_grid(**GRID, executor=parallel_executor)) == serial_maps


@pytest.mark.slow
def test_analyze_command_takes_the_executor_flags(tmp_path, capsys):
    from toe_env.cli import main

    base = ["analyze", "--walker", "planar", "--slopes", "0.004,0.012", "--toe-heights",
            "none,0.03", "--starts", "8", "--basin-trials", "1", "--basin-sizes", "1e-6",
            "--basin-steps", "5", "--no-plots", "--no-progress"]
    tables = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        assert main([*base, "--workers", workers, "--out", str(out)]) == 0
        tables.append((out / "gaits_planar.csv").read_text())
    assert tables[0] == tables[1]
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main([*base, "--workers", "0", "--out", str(tmp_path / "x")])
    assert exit_.value.code == 2 and "--workers" in capsys.readouterr().err
