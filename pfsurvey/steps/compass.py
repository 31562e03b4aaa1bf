"""Absolute heading from the phone's compass: per-sample headings and the walk's offset.

The gyroscope gives the heading *change* of a walk; the compass gives the heading itself,
but indoors it is disturbed by steel, lifts and cabinets. So the compass is not used step
by step: `estimate_heading` fits the one constant offset (plus, on long walks, a small
linear drift of the residual gyro bias) between the compass heading and the bias-corrected
gyro heading over the whole walk with a redescending (Gaussian-kernel) circular estimator,
and the offset at the walk's start is the start heading the filters begin from.

Conventions: the floor frame's headings are 0 = +x, counter-clockwise positive, rad. A
floor's ``north_deg`` is the direction of magnetic north in that frame, degrees
counter-clockwise from +x (ILC20: x east, y north, so 90). An azimuth is clockwise from
magnetic north. The phone is held flat, its +y axis pointing where the surveyor walks, so
the phone's heading is the heading of its +y axis projected on the horizontal plane:
``floor heading = north - azimuth``.

Two sources: the tilt-compensated magnetometer (`mag_azimuth`, gravity from the low-passed
accelerometer) and Android's rotation vector (`rotvec_azimuth`, a unit quaternion from the
phone frame to east-north-up, whose yaw is itself fused from the magnetometer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from pfsurvey.steps.accel_grid import AccelGrid, accel_grid
from pfsurvey.steps.vec3 import columns, cross3, dot3, norm3

__all__ = [
    "SOURCES",
    "HeadingEstimate",
    "rotvec_azimuth",
    "mag_azimuth",
    "floor_heading",
    "wrap",
    "sample_offsets",
    "estimate_heading",
    "walk_heading",
    "field_ok",
    "step_headings",
]

#: heading sources, best first: given in walk.toml, rotation vector, magnetometer, none
SOURCES = ("given", "rotvec", "compass", "none")


@overload
def wrap(a: float) -> float: ...
@overload
def wrap(a: np.ndarray) -> np.ndarray: ...
def wrap(a: np.ndarray | float) -> np.ndarray | float:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def rotvec_azimuth(q: np.ndarray) -> np.ndarray:
    """Azimuth of the phone's +y axis from a rotation vector (Android TYPE_ROTATION_VECTOR).

    Parameters
    ----------
    q : (n, 3) or (n, 4) float
        Quaternion components x, y, z [, w] of the rotation from the phone frame to
        east-north-up; without w, ``w = sqrt(1 - x^2 - y^2 - z^2)`` (as Android logs it).

    Returns
    -------
    (n,) float64, rad, clockwise from magnetic north
    """
    q = np.asarray(q, dtype=np.float64)
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    w = q[:, 3] if q.shape[1] > 3 else np.sqrt(np.clip(1.0 - x * x - y * y - z * z, 0.0, None))
    east = 2.0 * (x * y - w * z)  # R[0, 1]: east component of the phone's +y axis
    north = 1.0 - 2.0 * (x * x + z * z)  # R[1, 1]
    return np.arctan2(east, north)


def mag_azimuth(
    t_mag_ms: np.ndarray,
    mag: np.ndarray,
    t_acc_ms: np.ndarray,
    acc: np.ndarray,
    gravity_tau_s: float = 1.0,
    grid: AccelGrid | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tilt-compensated compass: azimuth of the phone's +y axis at each magnetometer sample.

    Parameters
    ----------
    t_mag_ms, mag : (n,) int64 ms and (n, 3) uT, phone frame
    t_acc_ms, acc : (m,) int64 ms and (m, 3) m/s^2, phone frame
    gravity_tau_s : float, s
        Low-pass time constant of the gravity ("up") estimate.
    grid : AccelGrid, optional
        The accelerometer's grid (`pfsurvey.steps.accel_grid`): the PDR's gravity
        estimate, computed once.

    Returns
    -------
    azimuth : (n,) float64, rad, clockwise from magnetic north
    magnitude : (n,) float64, uT, the field's strength
    dip : (n,) float64, rad, the field's angle below the horizontal (positive downwards)
    """
    # on columns (`pfsurvey.steps.vec3`): the same numbers as the (n, 3) array forms
    # (b * up).sum(axis=1), np.cross and np.linalg.norm, at a fraction of their cost
    b = columns(mag)
    up = accel_grid(t_acc_ms, acc, grid).up_columns_at(t_mag_ms, gravity_tau_s)
    vert = dot3(b, up)
    north = (b[0] - vert * up[0], b[1] - vert * up[1], b[2] - vert * up[2])  # to magnetic north
    east = cross3(north, up)
    fwd = (0.0 - up[1] * up[0], 1.0 - up[1] * up[1], 0.0 - up[1] * up[2])  # phone +y, level
    az = np.arctan2(dot3(fwd, east), dot3(fwd, north))
    magnitude = norm3(b)
    dip = np.arctan2(-vert, norm3(north))
    return az, magnitude, dip


def floor_heading(azimuth: np.ndarray, north_deg: float) -> np.ndarray:
    """Floor-frame heading (0 = +x, counter-clockwise, rad) of an azimuth (clockwise from north)."""
    return wrap(math.radians(north_deg) - np.asarray(azimuth, dtype=np.float64))


def sample_offsets(
    t_ms: np.ndarray, heading: np.ndarray, rows_t_ms: np.ndarray, rows_yaw: np.ndarray
) -> np.ndarray:
    """Compass heading minus gyro heading at each compass sample, rad in [-pi, pi).

    ``rows_yaw`` (k,) is the gyro heading (cumulative heading change, rad) at the times
    ``rows_t_ms`` (k,); it is interpolated (unwrapped) to the compass times ``t_ms``.
    """
    yaw = np.interp(
        np.asarray(t_ms, np.float64),
        np.asarray(rows_t_ms, np.float64),
        np.asarray(rows_yaw, np.float64),
    )
    return wrap(np.asarray(heading, np.float64) - yaw)


@dataclass(frozen=True)
class HeadingEstimate:
    """The walk's absolute heading, as `estimate_heading` found it.

    Attributes
    ----------
    source : {"given", "rotvec", "compass", "none"}
    start_rad : float
        Heading at the walk's start in the floor frame (the gyro heading's offset at t0),
        rad; NaN when the source is "none".
    sigma_rad : float
        Its standard deviation, rad; NaN when "none".
    drift_rads : float
        Fitted residual gyro drift, rad/s (0 when not fitted).
    usable_share : float
        Share of the walk's steps whose compass reading passed the field check and agreed
        with the fit (within ``inlier_deg``), each step weighted as in the fit by its time
        since the start (``start_tau_s``).
    spread_rad : float
        Circular standard deviation of the agreeing steps' residuals, rad.
    second_mode : float
        Score of the best offset more than 45 deg from the chosen one, relative to it
        (near 1: the compass points two ways).
    reason : str
        Why the estimate is "none" (empty otherwise).
    """

    source: str
    start_rad: float
    sigma_rad: float
    drift_rads: float = 0.0
    usable_share: float = 0.0
    spread_rad: float = float("nan")
    second_mode: float = float("nan")
    reason: str = ""

    @property
    def usable(self) -> bool:
        return self.source != "none"

    @staticmethod
    def none(reason: str, **kw) -> HeadingEstimate:
        return HeadingEstimate("none", float("nan"), float("nan"), reason=reason, **kw)


def field_ok(
    values: np.ndarray,
    magnitude: np.ndarray | None = None,
    dip: np.ndarray | None = None,
    max_field_dev: float = 0.15,
    max_dip_dev_deg: float = 10.0,
) -> np.ndarray:
    """Samples whose field passes the check: finite ``values``, field strength within
    ``max_field_dev`` of the walk's median and dip within ``max_dip_dev_deg`` of its median
    (a local anomaly changes both; the Earth's field is the same everywhere on a floor)."""
    ok = np.isfinite(np.asarray(values, np.float64))
    if magnitude is not None:
        m = np.asarray(magnitude, np.float64)
        ref = float(np.median(m[ok])) if ok.any() else float("nan")
        ok &= np.abs(m - ref) <= max_field_dev * ref
    if dip is not None:
        dp = np.asarray(dip, np.float64)
        ref = float(np.median(dp[ok])) if ok.any() else float("nan")
        ok &= np.abs(dp - ref) <= math.radians(max_dip_dev_deg)
    return ok


def step_headings(
    t_ms: np.ndarray, heading: np.ndarray, rows_t_ms: np.ndarray, ok: np.ndarray | None = None
) -> np.ndarray:
    """Compass heading of each step-table row: the circular mean of the samples between
    the previous row's time and its own (row 0: the samples up to its time).

    Parameters
    ----------
    t_ms : (n,) int64 ms; heading : (n,) rad, floor frame; rows_t_ms : (k,) int64 ms
    ok : (n,) bool, optional
        Samples to use (`field_ok`); a row without one is NaN.

    Returns
    -------
    (k,) float64, rad in [-pi, pi) or NaN
    """
    rows = np.asarray(rows_t_ms, np.float64)
    k = rows.size
    h = np.asarray(heading, np.float64)
    ok = np.isfinite(h) if ok is None else (np.asarray(ok, bool) & np.isfinite(h))
    bins = np.clip(np.searchsorted(rows, np.asarray(t_ms, np.float64), side="left"), 0, k - 1)
    mean, n = _step_means(bins, k, ok, h)
    return np.where(n > 0, wrap(mean), np.nan)


def _step_means(bins: np.ndarray, k: int, ok: np.ndarray, d: np.ndarray):
    """Per-bin circular mean of ``d`` over the samples with ``ok``; (k,) mean, (k,) count."""
    c = np.bincount(bins[ok], np.cos(d[ok]), minlength=k)
    s = np.bincount(bins[ok], np.sin(d[ok]), minlength=k)
    n = np.bincount(bins[ok], minlength=k).astype(np.float64)
    return np.arctan2(s, c), n


def estimate_heading(
    t_ms: np.ndarray,
    offsets: np.ndarray,
    rows_t_ms: np.ndarray,
    *,
    source: str,
    magnitude: np.ndarray | None = None,
    dip: np.ndarray | None = None,
    max_field_dev: float = 0.15,
    max_dip_dev_deg: float = 10.0,
    kernel_deg: float = 20.0,
    inlier_deg: float = 30.0,
    max_drift_degs: float = 0.0,
    drift_min_s: float = 120.0,
    corr_steps: float = 5.0,
    sigma_floor_deg: float = 5.0,
    min_usable_share: float = 0.2,
    max_spread_deg: float = 30.0,
    max_second_mode: float = 0.7,
    start_tau_s: float = 120.0,
) -> HeadingEstimate:
    """Fit the constant offset (and small drift) between compass and gyro headings.

    Samples are grouped by the step intervals of ``rows_t_ms`` (a sample before the first
    row joins row 0's group, the standing start): each step contributes the circular mean
    of its samples' offsets, weighted by the square root of how many of them pass the field
    check (magnitude within ``max_field_dev`` of the walk's median, dip within
    ``max_dip_dev_deg`` of its median) and by ``exp(-(t_k - t_0) / start_tau_s)``: the
    offset wanted is the one at the start, and the residual gyro drift (up to ~0.05 deg/s
    after the bias taken at rest) makes late steps less telling, while the compass's
    spatially correlated errors need many places to average out (simulated 600 s walks:
    start error rms 16 deg with equal weights, 8 deg with 120 s). The offset ``o`` (and
    drift ``b``) maximise ``sum_k w_k exp(-e_k^2 / 2 s^2)`` with
    ``e_k = wrap(m_k - o - b (t_k - t_0))`` and ``s = kernel_deg`` (a grid over ``o`` at 1
    deg and, when ``max_drift_degs > 0`` on walks of ``drift_min_s`` or longer, over
    ``|b| <= max_drift_degs``; then a few reweighted means): a redescending estimator, so
    outlier steps of a local anomaly get no weight. A fitted drift trades off against the
    offset (on the simulated walks it hit its bounds and doubled the start error), so it is
    off by default.

    Parameters
    ----------
    t_ms : (n,) int64, ms, compass sample times (increasing)
    offsets : (n,) float, rad, compass heading minus gyro heading (`sample_offsets`)
    rows_t_ms : (k,) int64, ms, step table row times (row 0 = the start)
    source : str
        Recorded as the estimate's source ("rotvec" or "compass").
    magnitude, dip : (n,) float, optional
        Field strength (uT) and dip (rad) per sample for the field check.

    Returns
    -------
    HeadingEstimate
        ``source`` is "none" when fewer than ``min_usable_share`` of the steps agree, when
        the agreeing steps spread more than ``max_spread_deg``, or when a second offset
        scores more than ``max_second_mode`` of the best (the compass contradicts itself).
    """
    t = np.asarray(t_ms, np.float64)
    d = np.asarray(offsets, np.float64)
    rows = np.asarray(rows_t_ms, np.float64)
    k = rows.size
    if t.size == 0 or k == 0:
        return HeadingEstimate.none("no compass samples")
    ok = field_ok(d, magnitude, dip, max_field_dev, max_dip_dev_deg)
    bins = np.clip(np.searchsorted(rows, t, side="left"), 0, k - 1)
    mean, n = _step_means(bins, k, ok, d)
    has = n > 0
    if has.sum() < 3:
        return HeadingEstimate.none("fewer than 3 steps with a usable compass reading")
    tk = (rows - rows[0]) / 1000.0
    w = np.sqrt(n[has])  # samples within a step are strongly correlated
    tw = np.ones(k)  # the offset at the start: early steps count most
    if np.isfinite(start_tau_s):
        tw = np.exp(-((rows - rows[0]) / 1000.0) / start_tau_s)
        w = w * tw[has]
    mk, tk = mean[has], tk[has]
    s2 = 2.0 * math.radians(kernel_deg) ** 2
    grid = np.radians(np.arange(-180.0, 180.0, 1.0))
    drifts = [0.0]
    if tk[-1] >= drift_min_s and max_drift_degs > 0:
        drifts = list(np.radians(np.linspace(-max_drift_degs, max_drift_degs, 11)))
    best: tuple[float, float, float, np.ndarray | None] = (-1.0, 0.0, 0.0, None)
    for b in drifts:
        e = wrap(mk[None, :] - b * tk[None, :] - grid[:, None])
        score = (w[None, :] * np.exp(-e * e / s2)).sum(axis=1)
        i = int(np.argmax(score))
        if score[i] > best[0]:
            best = (float(score[i]), float(grid[i]), float(b), score)
    top, o, b, score = best
    if score is None:
        raise RuntimeError("estimate_heading: no drift gave a finite compass score")
    far = np.abs(wrap(grid - o)) > math.radians(45.0)  # does the compass point two ways?
    second = float(score[far].max() / top) if far.any() and top > 0 else 0.0
    for _ in range(5):  # reweighted refinement of o (b kept from the grid)
        e = wrap(mk - b * tk - o)
        ww = w * np.exp(-e * e / s2)
        o = float(wrap(o + math.atan2((ww * np.sin(e)).sum(), (ww * np.cos(e)).sum())))
    e = wrap(mk - b * tk - o)
    inl = np.abs(e) <= math.radians(inlier_deg)
    usable = float((tw[has] * inl).sum() / tw.sum())  # with the fit's own time weights
    kw: dict[str, Any] = dict(drift_rads=b, usable_share=usable, second_mode=second)
    if not inl.any():
        return HeadingEstimate.none("no step agrees with the compass fit", **kw)
    wi = tw[has][inl]
    c, s = (wi * np.cos(e[inl])).sum() / wi.sum(), (wi * np.sin(e[inl])).sum() / wi.sum()
    spread = float(math.sqrt(max(-2.0 * math.log(max(math.hypot(c, s), 1e-12)), 0.0)))
    kw["spread_rad"] = spread
    if usable < min_usable_share:
        return HeadingEstimate.none(f"only {usable:.0%} of steps agree with the compass", **kw)
    if spread > math.radians(max_spread_deg):
        return HeadingEstimate.none(
            f"compass residuals spread {math.degrees(spread):.0f} deg", **kw
        )
    if second > max_second_mode:
        return HeadingEstimate.none(
            f"the compass points two ways (second mode at {second:.0%} of the best)", **kw
        )
    wi = w[inl]
    n_eff = max(float(wi.sum() ** 2 / (wi * wi).sum()) / corr_steps, 1.0)
    sigma = math.hypot(spread / math.sqrt(n_eff), math.radians(sigma_floor_deg))
    return HeadingEstimate(source, float(wrap(o)), sigma, **kw)


def walk_heading(
    rows_t_ms: np.ndarray,
    dtheta: np.ndarray,
    north_deg: float | None,
    *,
    accel: tuple[np.ndarray, np.ndarray],
    mag: tuple[np.ndarray, np.ndarray] | None = None,
    rotvec: tuple[np.ndarray, np.ndarray] | None = None,
    prefer: str = "auto",
    gravity_tau_s: float = 1.0,
    grid: AccelGrid | None = None,
    **estimator,
) -> tuple[HeadingEstimate, np.ndarray]:
    """The walk's absolute start heading from its compass sources, and each row's compass.

    Parameters
    ----------
    rows_t_ms : (k,) int64, ms
        Times of the step table's rows at which the gyro heading is known (the detection
        times: heading changes are integrated between them).
    dtheta : (k,) float, rad
        Heading change per row (`pfsurvey.steps.pdr.step_dtheta`); their cumulative sum
        is the gyro heading, 0 at row 0.
    north_deg : float or None
        Magnetic north in the floor frame; None gives "none".
    accel : (t_ms (m,), xyz (m, 3))
        Accelerometer, m/s^2 (gravity for the tilt compensation).
    mag, rotvec : (t_ms (n,), xyz (n, 3)) or None
        Magnetometer (uT) and rotation vector (quaternion x, y, z).
    prefer : {"auto", "rotvec", "compass", "none"}
        "auto" tries the rotation vector, then the magnetometer when there is none or it
        yields "none".
    gravity_tau_s : float, s
    grid : AccelGrid, optional
        ``accel``'s grid (`pfsurvey.steps.accel_grid`), shared with the PDR.
    **estimator
        Passed to `estimate_heading`.

    Returns
    -------
    estimate : HeadingEstimate
        ``start_rad`` is the heading at row 0 in the floor frame.
    per_row : (k,) float64, rad
        The chosen source's compass heading of each row (`step_headings`, samples that pass
        `field_ok`); all NaN when the estimate is "none".
    """
    rows = np.asarray(rows_t_ms, np.int64)
    nan = np.full(rows.size, np.nan)
    if prefer == "none":
        return HeadingEstimate.none("steps.heading_source is none"), nan
    if north_deg is None:
        return HeadingEstimate.none("the floor has no north_deg in building.toml"), nan
    yaw = np.cumsum(np.asarray(dtheta, np.float64))
    order = {"auto": ("rotvec", "compass"), "rotvec": ("rotvec",), "compass": ("compass",)}[prefer]
    est = HeadingEstimate.none("no magnetometer or rotation vector")
    for src in order:
        if src == "rotvec":
            if rotvec is None or len(rotvec[0]) == 0:
                continue
            t = np.asarray(rotvec[0], np.int64)
            az, magnitude, dip = rotvec_azimuth(rotvec[1]), None, None
        else:
            if mag is None or len(mag[0]) == 0:
                continue
            t = np.asarray(mag[0], np.int64)
            az, magnitude, dip = mag_azimuth(t, mag[1], accel[0], accel[1], gravity_tau_s, grid)
        head = floor_heading(az, north_deg)
        off = sample_offsets(t, head, rows, yaw)
        est = estimate_heading(t, off, rows, source=src, magnitude=magnitude, dip=dip, **estimator)
        if est.usable:
            ok = field_ok(
                head,
                magnitude,
                dip,
                estimator.get("max_field_dev", 0.15),
                estimator.get("max_dip_dev_deg", 10.0),
            )
            return est, step_headings(t, head, rows, ok)
    return est, nan
