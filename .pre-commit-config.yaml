# The same checks as .ci/run, on every commit: `pre-commit install` once per clone.
# Every hook runs a pinned version: ruff from its own environment (additional_dependencies),
# mypy from the project's environment, where it sees numpy, pandas, shapely and the rest
# (`pip install -e ".[test,dev]"` installs the mypy pinned in pyproject's dev extra).
# tests/test_habits.py checks that these pins and pyproject's are the same.
minimum_pre_commit_version: "4.0.0"
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types: [python]
      - id: mypy
        name: mypy (pfsurvey/, mypy==2.5.0 from the dev extra)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
