# The checks of .ci/run, before each commit: `pre-commit install` once (pre-commit is in
# the [test] extra). Local hooks on the tools the [test] extra installs: nothing is
# downloaded when they run.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: python3 -m ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: python3 -m ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy-baseline
        name: mypy, no error beyond tests/type_baseline.txt
        entry: python3 tests/test_type_baseline.py
        language: system
        types: [python]
        pass_filenames: false
