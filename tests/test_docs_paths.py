"""No committed file under docs/ or README.md names a path of the machine that made it: a
temporary folder, the checkout's location, a home folder, or a virtual environment's bin
folder. (A relative `. .venv/bin/activate` in a set-up command is portable and allowed.)"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Folders not checked yet, with the reason (none now: the compare reports' "Made by"
#: lines and run dirs were made portable; a folder added here must say why, and the test
#: below fails once it is clean).
KNOWN_EXCEPTIONS: dict[str, str] = {}

MACHINE_PATH = re.compile(
    r"(?<![\w.~/-])/(?:tmp|work|home|root|Users|private/var|var/folders)/"  # absolute roots
    r"|(?<![\w~])/[^\s`'\"()]*venv/bin/"  # an absolute path into a venv's bin folder
    r"|(?<![\w/.])\.?venv/bin/(?:python|pip)\b"  # the checkout's venv interpreter or pip
)


def _committed_files() -> list[Path]:
    """docs/** and README.md as git tracks them (the working tree if there is no git)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--", "docs", "README.md"], cwd=ROOT,
                             capture_output=True, check=True, text=True).stdout
        files = [ROOT / p for p in out.split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        files = [*(ROOT / "docs").rglob("*"), ROOT / "README.md"]
    return sorted(p for p in files if p.is_file())


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None  # binary (images)
    return data.decode("utf-8", errors="replace")


def test_machine_path_pattern():
    for bad in ("--runs-root /tmp/lead/q", "`/work/main/x`", "/home/walker/toe_env",
                "/root/.cache", "/opt/app/.venv/bin/python -m toe_env.cli",
                ".venv/bin/python -m toe_env.cli compare"):
        assert MACHINE_PATH.search(bad), bad
    for good in (". .venv/bin/activate && pip install x", "docs/tmp/x", "runs/tmp/x",
                 "https://example.org/home/x", "~/venv/bin/pip install", "~/toe_env: ."):
        assert not MACHINE_PATH.search(good), good


def test_no_machine_paths_in_docs_or_readme():
    files = _committed_files()
    assert (ROOT / "README.md") in files
    hits = []
    for path in files:
        rel = path.relative_to(ROOT).as_posix()
        if any(rel.startswith(prefix) for prefix in KNOWN_EXCEPTIONS):
            continue
        text = _text(path)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            m = MACHINE_PATH.search(line)
            if m:
                hits.append(f"{rel}:{n}: {m.group(0)!r} in {line.strip()[:100]!r}")
    assert not hits, "machine paths in committed docs:\n" + "\n".join(hits)


@pytest.mark.parametrize("prefix", sorted(KNOWN_EXCEPTIONS))
def test_known_exceptions_still_needed(prefix):
    """An exception whose folder has become clean must be dropped from the list."""
    dirty = [p for p in _committed_files()
             if p.relative_to(ROOT).as_posix().startswith(prefix)
             and (t := _text(p)) is not None and MACHINE_PATH.search(t)]
    assert dirty, f"{prefix} has no machine path any more: remove it from KNOWN_EXCEPTIONS"


def test_relative_links_resolve():
    """Every relative Markdown link of README.md and the docs pages (docs/compare/
    aside, as above) names a file or folder of the checkout."""
    link = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
    broken = []
    for path in _committed_files():
        rel = path.relative_to(ROOT).as_posix()
        if path.suffix != ".md" or any(rel.startswith(p) for p in KNOWN_EXCEPTIONS):
            continue
        for target in link.findall(path.read_text()):
            if "://" not in target and not target.startswith("mailto:") \
                    and not (path.parent / target).exists():
                broken.append(f"{rel}: {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)
