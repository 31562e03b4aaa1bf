"""The ``pfsurvey`` command: the typer app (`pfsurvey.cli.app`) and its command groups.

``pfsurvey.cli:app`` is the console entry point (pyproject ``[project.scripts]``) and
``python -m pfsurvey`` runs it. The modules: `app` (``run``, the stage commands, config,
nightly, simulate), `artefacts` (status, show, evaluate, report, gc, ...), `floorplan`,
`gsd` and `tools` (the importers and helpers), `common` (shared options and error exits).
"""

from pfsurvey.cli.app import app, main

__all__ = ["app", "main"]
