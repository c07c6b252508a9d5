# The same lint as .ci/run: ruff and mypy with the settings in pyproject.toml, run from the
# environment the README's set-up made (pip install ".[test,zoo,lint]"), so the versions are
# the project's and no hook is downloaded. Install the hook with: pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: mypy
        name: mypy
        # mypy checks the files listed in pyproject.toml (the whole tree), not only the
        # staged ones: a change can break a caller it does not touch.
        entry: mypy
        language: system
        types_or: [python, pyi]
        pass_filenames: false
        require_serial: true
