"""Survey simulator: office buildings, a surveyor, raw phone sensors and dense ground truth.

The surveyor follows the survey guidelines (issue 3).

Entry point: `simulate_building` (`pfsurvey.sim.build`). Modules: ``layout`` (floors),
``navgraph`` (walkable straight moves), ``surveyor`` (route and gait), ``sensors``
(accelerometer, gyroscope), ``magnetic``, ``wifi``, ``manual`` (reference grid survey),
``fields`` (smooth random fields). Its configuration, `SimConfig`, lives on the config
floor (`pfsurvey.config.sim`).

``simulate_building`` is imported lazily so that importing `pfsurvey.sim` does not load
the simulator.
"""

from __future__ import annotations

__all__ = ["simulate_building", "SimConfig"]


def __getattr__(name):
    if name == "simulate_building":
        from pfsurvey.sim.build import simulate_building

        return simulate_building
    if name == "SimConfig":
        from pfsurvey.config.sim import SimConfig

        return SimConfig
    raise AttributeError(name)
