"""``pfsurvey report``: an HTML report a surveyor plans the next walk from.

Written under ``<art>/report/``.

* ``index.html``: every building and floor under the artefact root, with how its artefacts
  were made (manifests: when, config, stage times), walks, coverage and verdicts.
* ``buildings/<building>/<floor>/index.html``: the floor page. The sortable walk table (p50/p90 per
  method, room accuracy, closures, quality verdict, heading source, stage time, tiered
  warnings); all published walks over the floorplan and the floor image; coverage (the
  walkable area within 2 m of a published path) and the rooms no walk entered; survey-point
  density; map confidence (GP posterior sd over APs: where to walk next); the strongest
  APs' maps; RSS90 and positioning.
* ``buildings/<building>/<floor>/walk-<walk>.html``: a walk's figures zoomed to its extent
  (trajectories, baselines, closures, particle cloud), verdict and stages.
* ``summary.json``: the figures the pages print, for scripts.

Figures are rendered in worker processes (`pfsurvey.report.figures`); the folder is
self-contained (relative links, inline CSS/JS, no network).
"""

from pfsurvey.report.build import write_report
from pfsurvey.report.checks import walk_warnings
from pfsurvey.report.collect import walk_notes
from pfsurvey.report.coverage import floor_coverage

__all__ = ["write_report", "walk_warnings", "walk_notes", "floor_coverage"]
