"""The generated docs (agents/docs_pages.py) against what they are generated from: a spec
page for every registered id whose spaces are gym.make(ID)'s, and the README's leaderboard
equal to the committed reports."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import toe_env
from agents import docs_pages
from toe_env.cli_types import CLIParser
from toe_env.tasks import TASKS

ROOT = Path(__file__).resolve().parents[1]
V1_IDS = [i for i in toe_env.ENV_IDS if i.endswith("-v1")]


def _page(env_id: str) -> str:
    path = ROOT / docs_pages.ENVS_DIR / f"{env_id}.md"
    assert path.is_file(), f"no spec page for {env_id}: run `toe-walker docs`"
    return path.read_text()


def _section(text: str, heading: str) -> str:
    m = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert m, f"no '## {heading}' section"
    return m.group(1)


def test_every_task_is_a_registered_v1_id():
    assert V1_IDS, "no -v1 id registered"
    assert sorted(t.id for t in TASKS) == sorted(V1_IDS)


@pytest.mark.parametrize("env_id", V1_IDS)
def test_page_has_gymnasium_sections(env_id):
    text = _page(env_id)
    assert text.splitlines()[2] == f"# {env_id}"
    for heading in docs_pages.MAIN_SECTIONS:
        _section(text, heading)


@pytest.mark.parametrize("env_id", V1_IDS)
def test_page_spaces_agree_with_gym_make(env_id):
    text = _page(env_id)
    env = gym.make(env_id)
    try:
        assert f"`{env.action_space}`" in _section(text, "Action Space")
        obs = _section(text, "Observation Space")
        assert f"`Box(low, high, {env.observation_space.shape}, float32)`" in obs
        rows = re.findall(r"^\| (\d+) \| `(\w+)` \| [^|]* \| [^|]* \| (\S+) \| (\S+) \|$", obs, re.M)
        structure = env.unwrapped.observation_structure
        assert [(int(i), name) for i, name, _, _ in rows] == [
            (sl.start, name) for name, sl in structure.items()]
        low = np.array([float(r[2]) for r in rows])
        high = np.array([float(r[3]) for r in rows])
        np.testing.assert_allclose(low, env.observation_space.low, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(high, env.observation_space.high, rtol=1e-5, atol=1e-9)
        # the step limit and the id's own arguments
        assert f"truncates at {env.spec.max_episode_steps:,} steps" in text
        args = _section(text, "Arguments")
        for name in env.spec.kwargs:
            assert re.search(rf"^\| `{name}` \| [^|]* \| this id \|", args, re.M), name
    finally:
        env.close()


def test_generated_files_are_current():
    """Fails when a page, docs/results.md or README.md's generated tables are missing or
    differ from what the specs, gym.make and the reports make now."""
    stale = docs_pages.stale_files(ROOT)
    assert not stale, f"stale or missing: {[str(p) for p in stale]} " \
                      "(run `toe-walker docs`)"


def test_readme_leaderboard_agrees_with_the_reports():
    readme = (ROOT / "README.md").read_text()
    start, end = docs_pages.LEADERBOARD_MARKERS
    block = readme[readme.index(start) + len(start):readme.index(end)].strip()
    reports = docs_pages.read_reports(ROOT)
    assert reports, "no report in docs/compare"
    assert block == docs_pages.leaderboard_block(reports)
    # and, independently of the generator's formatting, every rung's IQM is in its row
    lines = block.splitlines()
    superseded = {old.folder for old, _ in docs_pages.split_superseded(reports)[1]}
    for folder in sorted(p.parent for p in (ROOT / "docs/compare").glob("*/aggregate.json")):
        if folder.name in superseded:
            assert f"/{folder.name}/" not in block, folder.name
            continue
        row = next((ln for ln in lines if f"({docs_pages.REPORTS_DIR}/{folder.name}/" in ln),
                   None)
        assert row, f"no leaderboard row for {folder.name}"
        for rung in json.loads((folder / "aggregate.json").read_text())["rows"]:
            assert f"| {rung['iqm']:,.1f}" in row, (folder.name, rung["policy"])


def test_results_page_has_every_rung_with_seeds_and_steps():
    text = (ROOT / docs_pages.RESULTS).read_text()
    current, superseded = docs_pages.split_superseded(docs_pages.read_reports(ROOT))
    for old, new in superseded:
        assert f"- [{old.folder}](compare/{old.folder}/README.md)" in text
        assert f"replaced by [{new.folder}]" in text
    for rep in current:
        assert f"](compare/{rep.folder}/README.md)" in text
        for rung in rep.rungs:
            assert f"| {rung.name} | " in text
            if rung.trained:
                assert rung.steps, f"{rep.folder}: no training steps found for {rung.name}"
                assert f"{min(rung.steps):,}" in text


def _report(env_id: str, budget: str = "quick", course: bool = False):
    return docs_pages.Report(f"{env_id}-{budget}", "t", env_id, budget, course, 1, "b", ())


def test_a_v0_report_is_superseded_by_the_v1_report_of_its_task_and_budget():
    v0q, v0l = _report("ToeWalker-v0"), _report("ToeWalker-v0", "long")
    v1q = _report("ToeWalker-v1")
    c0, c1 = _report("ToeWalkerPlanar-v0", course=True), \
        _report("ToeWalkerPlanarCourse-v1", course=True)
    p0 = _report("ToeWalkerPlanar-v0")  # the planar id's own, not its course's
    current, superseded = docs_pages.split_superseded([v0q, v0l, v1q, c0, c1, p0])
    assert current == [v0l, v1q, c1, p0]
    assert superseded == [(v0q, v1q), (c0, c1)]
    block = docs_pages.leaderboard_block([v0q, v1q])
    assert "ToeWalker-v1-quick" in block and "ToeWalker-v0-quick" not in block


def test_readme_is_a_front_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) < 150
    for env_id in V1_IDS:
        assert f"(docs/envs/{env_id}.md)" in readme


def test_check_names_a_stale_or_missing_page(tmp_path, capsys):
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    shutil.copytree(ROOT / docs_pages.ENVS_DIR, tmp_path / docs_pages.ENVS_DIR)
    for agg in (ROOT / "docs/compare").glob("*/aggregate.json"):
        dst = tmp_path / "docs/compare" / agg.parent.name
        dst.mkdir(parents=True)
        for name in ("aggregate.json", "summary.json", "README.md"):
            shutil.copy(agg.parent / name, dst / name)
    shutil.copy(ROOT / docs_pages.RESULTS, tmp_path / docs_pages.RESULTS)
    assert docs_pages.main(["--check", "--root", str(tmp_path)]) == 0
    page = tmp_path / docs_pages.ENVS_DIR / f"{V1_IDS[0]}.md"
    page.write_text(page.read_text().replace("| 0 |", "| 9 |", 1))
    (tmp_path / docs_pages.ENVS_DIR / f"{V1_IDS[-1]}.md").unlink()
    capsys.readouterr()
    assert docs_pages.main(["--check", "--root", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert f"{V1_IDS[0]}.md" in err and f"{V1_IDS[-1]}.md" in err
    assert docs_pages.main(["--root", str(tmp_path)]) == 0  # rewrites them
    assert docs_pages.main(["--check", "--root", str(tmp_path)]) == 0


def test_bad_sources_end_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        docs_pages.main(["--root", str(tmp_path / "nowhere")])
    assert exc.value.code == 2
    (tmp_path / "docs/compare/X-v0-quick").mkdir(parents=True)
    (tmp_path / "docs/compare/X-v0-quick/aggregate.json").write_text("{}")
    (tmp_path / "README.md").write_text("# no markers\n")
    capsys.readouterr()
    assert docs_pages.main(["--check", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "X-v0-quick" in err[0], err


def test_register_adds_a_docs_subcommand(capsys):
    """What ``toe_env.cli`` gets once ``agents.docs_pages`` is among its command modules."""
    parser = CLIParser(prog="toe-walker")
    docs_pages.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["docs", "--check"])
    assert args.func(args) == 0
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["docs", "--root", "/nonexistent-checkout"])
    assert exc.value.code == 2
    assert "--root" in capsys.readouterr().err


def test_the_default_root_is_the_working_checkout_when_installed_elsewhere(tmp_path, monkeypatch):
    """Installed from a wheel, the module sits in site-packages (no README.md or docs/
    there): `toe-walker docs` then works on the checkout it is run in."""
    monkeypatch.setattr(docs_pages, "REPO_ROOT", tmp_path / "site-packages")
    monkeypatch.chdir(ROOT)
    assert docs_pages.default_root() == ROOT
    monkeypatch.setattr(docs_pages, "REPO_ROOT", ROOT)
    monkeypatch.chdir(tmp_path)
    assert docs_pages.default_root() == ROOT
