"""Surveyor check-ins: the taps along a walk that the pipeline weighs in.

``walks/<walk>/checkins.parquet`` holds one row per check-in:

    t_ms     int64   the tap's time on the walk's sensor clock (ms)
    x_m, y_m float64 the tapped position in the floor frame (m)
    sigma_m  float64 the tap's position uncertainty, one standard deviation (m)
    source   string  ``tap`` (the surveyor tapped it) or ``chain`` (the next walk's start,
                     recorded on the same floor by the same device moments later)

The walk's first tap is its start (walk.toml's start_x_m / start_y_m) and is not repeated
here. Every tap, the chosen check-ins among them, also stays in ``truth.parquet``, so that
taps not given to the pipeline still score it.

Which taps become check-ins is the importer's ``--checkins`` mode (`CheckinMode`):

    start     the first tap only (no check-ins)
    all       every tap after the first
    every:N   taps 0, N, 2N, ... (the first is the start); ``every:2`` gives every second
    end       the last tap
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.errors import InputError
from pfsurvey.files import read_table, write_table

__all__ = [
    "CHECKINS_FILE",
    "CHECKIN_SOURCES",
    "CheckinMode",
    "parse_checkin_mode",
    "write_checkins",
    "read_checkins",
]

CHECKINS_FILE = "checkins.parquet"
CHECKIN_SOURCES = ("tap", "chain")
CHECKIN_UNITS = {"t_ms": "ms", "x_m": "m", "y_m": "m", "sigma_m": "m"}
_COLUMNS = ["t_ms", "x_m", "y_m", "sigma_m", "source"]


@dataclass(frozen=True)
class CheckinMode:
    """Which of a walk's taps become check-ins (see the module docstring).

    Attributes
    ----------
    kind : str
        ``start``, ``all``, ``every`` or ``end``.
    every : int
        N of ``every:N`` (>= 1); 1 otherwise.
    """

    kind: str
    every: int = 1

    def select(self, n_taps: int) -> np.ndarray:
        """Indices (into the walk's taps in time order, 0 = the start) of the check-ins.

        Parameters
        ----------
        n_taps : int
            Number of taps of the walk, the start included.

        Returns
        -------
        ndarray of int, shape (k,)
            Sorted, never containing 0 (the start is walk.toml's).
        """
        if n_taps <= 1 or self.kind == "start":
            return np.zeros(0, dtype=np.int64)
        if self.kind == "all":
            return np.arange(1, n_taps, dtype=np.int64)
        if self.kind == "end":
            return np.array([n_taps - 1], dtype=np.int64)
        return np.arange(self.every, n_taps, self.every, dtype=np.int64)

    def __str__(self) -> str:
        return f"every:{self.every}" if self.kind == "every" else self.kind


def parse_checkin_mode(text: str, what: str = "--checkins") -> CheckinMode:
    """Parse ``start|all|every:N|end``.

    Raises
    ------
    ValueError
        Naming ``what`` for anything else (N must be an integer >= 1).
    """
    t = str(text).strip().lower()
    if t in ("start", "all", "end"):
        return CheckinMode(t)
    m = re.fullmatch(r"every:(\d+)", t)
    if m and int(m.group(1)) >= 1:
        return CheckinMode("every", int(m.group(1)))
    raise ValueError(f"{what}: expected start, all, every:N (N >= 1) or end, got {text!r}")


def write_checkins(path: str | Path, df: pd.DataFrame) -> None:
    """Write a check-in table (columns as in the module docstring), sorted by time."""
    out = pd.DataFrame(
        {
            "t_ms": np.asarray(df["t_ms"], dtype=np.int64),
            "x_m": np.asarray(df["x_m"], dtype=np.float64),
            "y_m": np.asarray(df["y_m"], dtype=np.float64),
            "sigma_m": np.asarray(df["sigma_m"], dtype=np.float64),
            "source": pd.Series(df["source"], dtype=object).astype(str).to_numpy(),
        }
    )
    out = out.sort_values("t_ms", kind="stable").reset_index(drop=True)
    _validate(Path(path), out)
    write_table(path, out, units=CHECKIN_UNITS)


def read_checkins(path: str | Path) -> pd.DataFrame:
    """Read and validate ``checkins.parquet``.

    Returns
    -------
    DataFrame
        t_ms (int64), x_m, y_m, sigma_m (float64), source (str), sorted by t_ms.

    Raises
    ------
    InputError
        Naming the file and column, for a missing column, a non-numeric or non-finite
        value, sigma_m <= 0, an unknown source or times out of order.
    """
    path = Path(path)
    df = read_table(path)
    missing = [c for c in _COLUMNS if c not in df.columns]
    if missing:
        raise InputError(path, f"missing columns {missing}")
    for c in ("t_ms", "x_m", "y_m", "sigma_m"):
        if not pd.api.types.is_numeric_dtype(df[c]) or pd.api.types.is_bool_dtype(df[c]):
            raise InputError(path, f"column {c!r} must be numeric, got {df[c].dtype}")
    df = df[_COLUMNS].astype({"t_ms": "int64", "x_m": "float64", "y_m": "float64"})
    df["sigma_m"] = df["sigma_m"].astype("float64")
    df["source"] = df["source"].astype(str)
    _validate(path, df)
    return df.reset_index(drop=True)


def _validate(path: Path, df: pd.DataFrame) -> None:
    for c in ("x_m", "y_m", "sigma_m"):
        v = df[c].to_numpy(dtype=float)
        if v.size and not np.isfinite(v).all():
            i = int(np.flatnonzero(~np.isfinite(v))[0])
            raise InputError(path, f"column {c!r} row {i}: not finite ({v[i]})")
    s = df["sigma_m"].to_numpy(dtype=float)
    if s.size and (s <= 0).any():
        i = int(np.flatnonzero(s <= 0)[0])
        raise InputError(path, f"column 'sigma_m' row {i}: must be > 0 m, got {s[i]}")
    bad = ~df["source"].isin(CHECKIN_SOURCES)
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(
            path,
            f"column 'source' row {i}: {df['source'].iloc[i]!r} is not one of {CHECKIN_SOURCES}",
        )
    t = df["t_ms"].to_numpy()
    if t.size > 1 and (np.diff(t) < 0).any():
        i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
        raise InputError(path, f"column 't_ms' goes backwards at row {i}")
