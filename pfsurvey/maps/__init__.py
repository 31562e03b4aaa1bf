"""Signal maps: survey points, GP maps, RSS90, one-shot positioning, floor classification.

The fingerprint database they feed is `pfsurvey.pipeline.fingerprint_db` (issue 6).

Modules: `survey` (label readings with positions), `grid` (map grid), `gp` (shared-
hyperparameter GP), `build` (a floor's map), `rss90`, `locate`, `floorclass`,
`fingerprints`, `synthetic` (test data).
"""

__all__: list[str] = []
