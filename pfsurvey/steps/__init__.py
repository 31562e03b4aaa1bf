"""Step detection and pedestrian dead reckoning (pure algorithms)."""

from pfsurvey.steps.detection import detect_steps, step_signal
from pfsurvey.steps.pdr import STEP_COLUMNS, pdr_table, pdr_track, yaw_rate

__all__ = ["detect_steps", "step_signal", "yaw_rate", "pdr_track", "pdr_table", "STEP_COLUMNS"]
