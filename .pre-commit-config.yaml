# The same checks as .ci/run, on every commit: `pre-commit install` once per clone.
# Local hooks: they run the ruff and mypy installed by `pip install -e ".[test,dev]"`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy (pfsurvey/)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
