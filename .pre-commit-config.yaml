# `pre-commit install` once; then every commit runs these on the staged files. The hooks use the
# project's .venv (python3.12 -m venv .venv && .venv/bin/pip install -e '.[test]').
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy pa_drake
        entry: .venv/bin/mypy pa_drake
        language: system
        types_or: [python, pyi]
        pass_filenames: false
