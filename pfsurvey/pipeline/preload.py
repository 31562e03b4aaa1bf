"""Imported by the forkserver before it forks pipeline workers: warms it (`warm`).

Its import is its whole effect; see `pfsurvey.pipeline.warm`. Set ``PFSURVEY_NO_WARM=1``
to leave workers cold (their first task then pays the imports, as without a forkserver).
"""

import os

from pfsurvey.pipeline.warm import warm

WARMED: dict[str, float] = {} if os.environ.get("PFSURVEY_NO_WARM") else warm()
