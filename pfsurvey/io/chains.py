"""Chained walks: the next walk's start as this walk's end check-in (issue 22).

A surveyor who stops one recording and starts the next where they stand gives walk k a
free end tap: walk k+1's start position. Walk k+1 chains onto walk k when both are on the
same floor, recorded by the same device, and walk k+1 starts at most
``checkins.chain_gap_s`` after walk k ends (and not before it). Walk k then gets one
check-in with ``source = "chain"``: t_ms = walk k's end on its own clock, x_m, y_m = walk
k+1's start, sigma_m = ``checkins.chain_sigma_m``.

What a walk's span and device are, from its ``walk.toml`` (first found wins):

    device    extra.device (the GetSensorData importer), extra.phone_model (ILC20);
              missing, empty or "unknown": unknown
    span      extra.t_first_ms / extra.t_last_ms or extra.first_t_ms / extra.last_t_ms
              (the sensor clock's first and last sample; import-gsd writes the latter),
              extra.start_time_ms / extra.end_time_ms (the ILC20 trace header, the same
              clock as its sensors), else the span of accel.parquet's t_ms

A walk with no known device never chains: two walks are only known to share a clock when
they share a phone. Sensor clocks of one phone are comparable across its logs (ILC20: Unix
ms; Android's sensor time stamps: time since boot, so a reboot between two logs shows as a
negative or huge gap and does not chain). The device is matched by its name: two phones of
one model recording side by side would share it, so an importer that knows a serial or
install id should put that in ``extra.device``.

`apply_chains` is the importers' call: it finds the chains of a building's floor and
merges them into each walk's ``checkins.parquet``, replacing the chain rows an earlier call
wrote and keeping the taps, so that calling it again (or re-importing) never duplicates.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from pfsurvey.errors import InputError
from pfsurvey.io.building import read_building, read_walk_toml, walk_dir
from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins, write_checkins

__all__ = [
    "WalkSpan",
    "Chain",
    "walk_span",
    "find_chains",
    "apply_chains",
    "read_walk_checkins",
    "checkin_summary",
]


@dataclass(frozen=True)
class WalkSpan:
    """What chain detection knows of one walk.

    Attributes
    ----------
    walk, floor : str
        Ids.
    device : str or None
        Phone model (None: unknown, never chains).
    t_first_ms, t_last_ms : int
        First and last instant of the recording on the walk's sensor clock, ms.
    start_x_m, start_y_m : float
        Start position (walk.toml), floor metres.
    """

    walk: str
    floor: str
    device: str | None
    t_first_ms: int
    t_last_ms: int
    start_x_m: float
    start_y_m: float


@dataclass(frozen=True)
class Chain:
    """Walk ``next_walk`` starts where and just after ``walk`` ended.

    Attributes
    ----------
    walk, next_walk, floor, device : str
        The chained pair, their floor and device.
    gap_s : float
        ``next_walk``'s start minus ``walk``'s end, s (>= 0).
    t_ms : int
        The check-in's time: ``walk``'s end on its sensor clock, ms.
    x_m, y_m : float
        The check-in's position: ``next_walk``'s start, floor metres.
    """

    walk: str
    next_walk: str
    floor: str
    device: str
    gap_s: float
    t_ms: int
    x_m: float
    y_m: float


def _int_or_none(v) -> int | None:
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, float) and math.isfinite(v):
        return int(round(v))
    if isinstance(v, str) and v.strip().lstrip("-").isdigit():
        return int(v.strip())
    return None


def walk_span(wdir: str | Path) -> WalkSpan:
    """Read one walk's `WalkSpan` from its directory (see the module docstring).

    Raises
    ------
    InputError
        Naming ``walk.toml`` (unreadable) or ``accel.parquet`` (needed for the span and
        missing or empty).
    """
    wdir = Path(wdir)
    meta = read_walk_toml(wdir / "walk.toml")
    ex = meta.extra or {}
    device = ex.get("device") or ex.get("phone_model")
    device = str(device).strip() if device is not None else None
    if not device or device.lower() == "unknown":
        device = None
    t0, t1 = None, None
    for a, b in (
        ("t_first_ms", "t_last_ms"),
        ("first_t_ms", "last_t_ms"),
        ("start_time_ms", "end_time_ms"),
    ):
        t0, t1 = _int_or_none(ex.get(a)), _int_or_none(ex.get(b))
        if t0 is not None and t1 is not None and t1 >= t0:
            break
        t0 = t1 = None
    if t0 is None or t1 is None:
        p = wdir / "accel.parquet"
        if not p.exists():
            raise InputError(p, "missing: no time span for chain detection")
        t = pq.read_table(p, columns=["t_ms"]).column("t_ms").to_numpy()
        if not t.size:
            raise InputError(p, "no samples: no time span for chain detection")
        t0, t1 = int(t.min()), int(t.max())
    return WalkSpan(
        meta.id, meta.floor, device, t0, t1, float(meta.start_x_m), float(meta.start_y_m)
    )


def _chains_of(spans: Iterable[WalkSpan], chain_gap_s: float) -> list[Chain]:
    """Chains among ``spans``: consecutive walks (by start) of one floor and device."""
    groups: dict[tuple[str, str], list[WalkSpan]] = {}
    for s in spans:
        if s.device is not None:
            groups.setdefault((s.floor, s.device), []).append(s)
    out = []
    for (floor, device), g in sorted(groups.items()):
        g.sort(key=lambda s: (s.t_first_ms, s.walk))
        for a, b in zip(g, g[1:]):
            gap_s = (b.t_first_ms - a.t_last_ms) / 1000.0
            if 0.0 <= gap_s <= chain_gap_s:
                out.append(
                    Chain(
                        a.walk, b.walk, floor, device, gap_s, a.t_last_ms, b.start_x_m, b.start_y_m
                    )
                )
    return sorted(out, key=lambda c: (c.floor, c.t_ms, c.walk))


def find_chains(
    bdir: str | Path, floor: str | None = None, chain_gap_s: float = 10.0
) -> list[Chain]:
    """The chained walks of a building directory (of one floor, or all).

    Parameters
    ----------
    bdir : path
        Building directory (``building.toml``, ``walks/<walk>/walk.toml``).
    floor : str, optional
        Only this floor's walks; default every floor.
    chain_gap_s : float
        Longest gap between walk k's end and walk k+1's start, s (``checkins.chain_gap_s``).

    Returns
    -------
    list of Chain
        Sorted by floor and time.

    Raises
    ------
    InputError
        For an unreadable building.toml or walk (naming the file).
    """
    meta = read_building(bdir)
    spans = [walk_span(walk_dir(bdir, w)) for w, f in meta.walks if floor is None or f == floor]
    return _chains_of(spans, chain_gap_s)


def apply_chains(
    bdir: str | Path,
    floor: str | None = None,
    chain_gap_s: float = 10.0,
    sigma_m: float = 2.5,
) -> list[Chain]:
    """Find the chains of ``bdir`` (one floor or all) and write them as check-ins.

    Each chained walk's ``checkins.parquet`` gets one ``source = "chain"`` row (see the
    module docstring); the chain rows an earlier call wrote for the walks considered are
    replaced, the taps kept. A walk left with no check-in at all loses its file. Calling
    it twice writes the same files.

    Parameters
    ----------
    bdir : path
        Building directory.
    floor : str, optional
        Only this floor's walks; default every floor.
    chain_gap_s : float
        ``checkins.chain_gap_s``, s.
    sigma_m : float
        The chain check-in's position sigma (``checkins.chain_sigma_m``), m.

    Returns
    -------
    list of Chain
        The chains written.

    Raises
    ------
    InputError
        For an unreadable building.toml, walk or existing checkins.parquet.
    """
    if not sigma_m > 0:
        raise ValueError(f"chain sigma_m must be > 0 m, got {sigma_m}")
    meta = read_building(bdir)
    walks = [w for w, f in meta.walks if floor is None or f == floor]
    chains = _chains_of((walk_span(walk_dir(bdir, w)) for w in walks), chain_gap_s)
    by_walk = {c.walk: c for c in chains}
    for w in walks:
        path = walk_dir(bdir, w) / CHECKINS_FILE
        old = read_checkins(path) if path.exists() else None
        keep = old[old["source"] != "chain"] if old is not None else None
        c = by_walk.get(w)
        rows = [] if keep is None or not len(keep) else [keep]
        if c is not None:
            rows.append(
                pd.DataFrame(
                    {
                        "t_ms": [c.t_ms],
                        "x_m": [c.x_m],
                        "y_m": [c.y_m],
                        "sigma_m": [float(sigma_m)],
                        "source": ["chain"],
                    }
                )
            )
        if rows:
            new = pd.concat(rows, ignore_index=True)
            if old is None or not _same(old, new):
                write_checkins(path, new)
        elif path.exists():
            path.unlink()
    return chains


def _same(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    b = b.sort_values("t_ms", kind="stable").reset_index(drop=True)
    a = a.reset_index(drop=True)
    return len(a) == len(b) and bool(
        (a["t_ms"].to_numpy() == b["t_ms"].to_numpy()).all()
        and np.allclose(
            a[["x_m", "y_m", "sigma_m"]].to_numpy(), b[["x_m", "y_m", "sigma_m"]].to_numpy()
        )
        and (a["source"].to_numpy() == b["source"].to_numpy()).all()
    )


def read_walk_checkins(wdir: str | Path) -> pd.DataFrame:
    """A walk's check-ins (`read_checkins`), or an empty table when it has none."""
    path = Path(wdir) / CHECKINS_FILE
    if path.exists():
        return read_checkins(path)
    return pd.DataFrame(
        {
            "t_ms": np.zeros(0, np.int64),
            "x_m": np.zeros(0),
            "y_m": np.zeros(0),
            "sigma_m": np.zeros(0),
            "source": np.zeros(0, dtype=object),
        }
    )


def checkin_summary(bdir: str | Path) -> list[dict]:
    """Per walk of ``bdir`` that has check-ins: building-level counts for status and report.

    Returns
    -------
    list of dict
        ``walk``, ``floor``, ``n_tap``, ``n_chain`` (rows of checkins.parquet by source),
        in building.toml's walk order; walks without check-ins are left out.

    Raises
    ------
    InputError
        For an unreadable building.toml or checkins.parquet.
    """
    out = []
    for w, f in read_building(bdir).walks:
        path = walk_dir(bdir, w) / CHECKINS_FILE
        if not path.exists():
            continue
        src = read_checkins(path)["source"]
        out.append(
            {
                "walk": w,
                "floor": f,
                "n_tap": int((src == "tap").sum()),
                "n_chain": int((src == "chain").sum()),
            }
        )
    return out
