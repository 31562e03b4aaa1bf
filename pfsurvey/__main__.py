"""``python -m pfsurvey`` = the ``pfsurvey`` command."""

from pfsurvey.cli import app

app()
