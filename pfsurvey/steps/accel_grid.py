"""The accelerometer on its uniform grid, and the filtered signals derived from it.

Each is computed once per walk.

Step detection (`pfsurvey.steps.detection.step_signal`), the PDR's "up" vector
(`pfsurvey.steps.pdr.up_vector`, for the gyro's yaw rate), the rest detection
(`pfsurvey.steps.pdr.rest_mask`), the compass's tilt compensation
(`pfsurvey.steps.compass.mag_azimuth`) and the stride (`pfsurvey.steps.stride`) all start
from the same resampled accelerometer, and two of them low-pass the same signal with the
same cut-off: the gravity estimate (three columns) and the 3 Hz magnitude. Each computed
them afresh, about half of the steps stage's own work on a 10-minute walk. An `AccelGrid`
holds them; the functions take one through their ``grid`` argument and give the same
numbers, bit for bit, as without it.
"""

from __future__ import annotations

import math

import numpy as np

from pfsurvey.steps.grid import lowpass, uniform_grid
from pfsurvey.steps.vec3 import Cols, columns, dot3, norm3

__all__ = ["AccelGrid", "accel_grid"]


class AccelGrid:
    """The accelerometer resampled onto its uniform grid (`uniform_grid`), and lazily
    computed, cached signals of it.

    Parameters
    ----------
    t_ms : (n,) int64, ms, strictly increasing
    acc : (n, 3) float, m/s^2, phone frame

    Attributes
    ----------
    t_ms : (n,) int64, ms, the input times (what the grid was built from)
    tg : (m,) float64, ms, grid times
    ag : (m, 3) float64, m/s^2, the accelerometer on the grid
    fs : float, Hz, the grid's sample rate
    """

    def __init__(self, t_ms: np.ndarray, acc: np.ndarray) -> None:
        self.t_ms = np.asarray(t_ms)
        self.tg, self.ag, self.fs = uniform_grid(
            self.t_ms, np.asarray(acc, dtype=np.float64).reshape(-1, 3)
        )
        self._cache: dict[tuple[str, float], np.ndarray] = {}

    def matches(self, t_ms: np.ndarray) -> bool:
        """Whether this grid was built from the times ``t_ms`` (same array or equal)."""
        t = np.asarray(t_ms)
        return t is self.t_ms or (t.shape == self.t_ms.shape and np.array_equal(t, self.t_ms))

    @property
    def magnitude(self) -> np.ndarray:
        """(m,) float64, m/s^2: the acceleration magnitude on the grid."""
        key = ("magnitude", 0.0)
        if key not in self._cache:
            a = columns(self.ag)
            self._cache[key] = np.sqrt(dot3(a, a))
        return self._cache[key]

    def magnitude_lowpass(self, cutoff_hz: float) -> np.ndarray:
        """(m,) float64, m/s^2: the magnitude low-passed at ``cutoff_hz`` (`lowpass`)."""
        key = ("magnitude_lowpass", float(cutoff_hz))
        if key not in self._cache:
            self._cache[key] = lowpass(self.magnitude, self.fs, cutoff_hz)
        return self._cache[key]

    def gravity(self, gravity_tau_s: float) -> np.ndarray:
        """(m, 3) float64, m/s^2: the accelerometer low-passed at ``1 / (2 pi tau)`` Hz."""
        key = ("gravity", float(gravity_tau_s))
        if key not in self._cache:
            self._cache[key] = lowpass(self.ag, self.fs, 1.0 / (2.0 * math.pi * gravity_tau_s))
        return self._cache[key]

    def up_at(self, t_out_ms: np.ndarray, gravity_tau_s: float) -> np.ndarray:
        """(k, 3) float64: unit "up" vectors at the times ``t_out_ms`` (ms, clamped to the
        grid's span), as `pfsurvey.steps.pdr.up_vector` defines them."""
        return np.column_stack(self.up_columns_at(t_out_ms, gravity_tau_s))

    def up_columns_at(self, t_out_ms: np.ndarray, gravity_tau_s: float) -> Cols:
        """`up_at` as its three (k,) columns."""
        g = self.gravity(gravity_tau_s)
        t_out = np.asarray(t_out_ms, dtype=np.float64)
        up = (
            np.interp(t_out, self.tg, g[:, 0]),
            np.interp(t_out, self.tg, g[:, 1]),
            np.interp(t_out, self.tg, g[:, 2]),
        )
        norm = norm3(up)
        norm[norm == 0] = 1.0
        return up[0] / norm, up[1] / norm, up[2] / norm


def accel_grid(t_ms: np.ndarray, acc: np.ndarray, grid: AccelGrid | None) -> AccelGrid:
    """``grid`` when it was built from ``t_ms``, else a new `AccelGrid` of ``t_ms, acc``.

    A grid built from other times is not used (a caller passing the wrong walk's grid gets
    the right numbers, at the old cost)."""
    if grid is not None and grid.matches(t_ms):
        return grid
    return AccelGrid(t_ms, acc)
