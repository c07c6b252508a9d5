"""The analysis layer's result files are written atomically (toe_env/fileio.py): a write
cut short before its rename leaves the previous file whole, and no temporary file."""

import os

import pytest

from toe_env.analytic import PAPER_INITIAL_STATE, PAPER_TOE, AnalyticWalker
from toe_env.analytic.analysis import GridRow, write_tables
from toe_env.analytic.plotting import plot_walk


class Killed(BaseException):
    """Stands for the process dying half-way through a write."""


@pytest.fixture
def kill_at_rename(monkeypatch):
    """From now on, a write dies where an atomic write renames its temporary file."""
    def replace(src, dst):
        raise Killed
    return lambda: monkeypatch.setattr(os, "replace", replace)


def _rows(toe):
    return [GridRow(model="planar", k=0.0, slope=s, toe=toe, arch=None, found=False)
            for s in (0.006, 0.009)]


def test_tables_cut_short_keep_the_old_ones(tmp_path, kill_at_rename):
    csv_p, json_p = write_tables(_rows(None), tmp_path, "gaits")
    before = csv_p.read_text(), json_p.read_text()
    kill_at_rename()
    with pytest.raises(Killed):
        write_tables(_rows(0.03), tmp_path, "gaits")
    assert (csv_p.read_text(), json_p.read_text()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gaits.csv", "gaits.json"]


def test_walk_plot_cut_short_keeps_the_old_one(tmp_path, kill_at_rename):
    walker = AnalyticWalker()
    walk = walker.walk(PAPER_INITIAL_STATE, PAPER_TOE, 1, record=True)
    png = tmp_path / "walk.png"
    plot_walk(walker, walk, str(png))
    before = png.read_bytes()
    kill_at_rename()
    with pytest.raises(Killed):
        plot_walk(walker, walk, str(png))
    assert png.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["walk.png"]


def test_a_plot_with_the_longest_name_allowed_is_written(tmp_path):
    """The temporary file of a 255-byte name fits too (issue 27: a 248-character --plot
    failed with 'File name too long')."""
    walker = AnalyticWalker()
    walk = walker.walk(PAPER_INITIAL_STATE, PAPER_TOE, 1, record=True)
    png = tmp_path / ("w" * 251 + ".png")
    plot_walk(walker, walk, str(png))
    assert [p.name for p in tmp_path.iterdir()] == [png.name] and png.stat().st_size > 0


@pytest.mark.parametrize("stage,failed", [("write", "gaits_planar.json"),
                                          ("replace", "gaits_planar.csv")])
def test_analyze_on_a_full_disk_is_one_line_naming_out_and_the_file(stage, failed, tmp_path,
                                                                     monkeypatch, full_disk,
                                                                     capsys):
    """Issue 27: a table of ``analyze`` that cannot be written (ENOSPC) is one line naming
    --out, the file (not its temporary file) and the full disk (it was a traceback), and
    leaves no temporary file. (The grid itself is stubbed: only the writes matter.)"""
    from toe_env.analytic import analysis
    from toe_env.cli import main

    monkeypatch.setattr(analysis, "analyze_grid", lambda *args, **kwargs: _rows(None))
    full_disk(stage)
    assert main(["analyze", "--walker", "planar", "--out", str(tmp_path), "--no-progress",
                 "--no-plots"]) == 2
    assert capsys.readouterr().err == (f"error: --out {tmp_path}: could not write "
                                       f"{tmp_path / failed} (the disk is full)\n")
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]
