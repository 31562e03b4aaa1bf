"""Property-based tests of the input readers (issue 24): any generated input either loads,
with the values it holds, or fails with the project's own error type naming the file. Never
a traceback, never a silent wrong value.

Readers covered: walk.toml (`read_walk_toml`), building.toml (`read_building`), the ILC20
trace parser (`read_trace`, both its fast and its line-by-line tokeniser).

Reusable pieces for another reader (e.g. a line-based logger format):

- `loads_or_names_file` runs a reader and checks the "loads, or fails naming the file"
  contract;
- `mutated_lines` turns a strategy of well-formed log lines into one of damaged files
  (fields dropped, doubled or replaced by junk, lines cut or run together, junk bytes);
- `toml_values` / `toml_tables` generate what a TOML document can hold.

The suite is sized for CI: every test has a capped ``max_examples`` and no deadline (the
machine is shared); together they run in well under 60 s.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pfsurvey.errors import PFSurveyError
from pfsurvey.io.building import (
    BUILDING_TOML_KEYS,
    TRUTH_KINDS,
    WALK_TOML_KEYS,
    WalkMeta,
    dumps_toml,
    read_building,
    read_walk_toml,
    write_walk_toml,
)
from pfsurvey.io.ilc_records import records_fast, records_slow
from pfsurvey.io.ilc_trace import read_trace

T = TypeVar("T")

#: the budget of one property test: small enough for CI on a shared machine
FAST = settings(
    max_examples=60,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ------------------------------------------------------------------ reusable helpers


def loads_or_names_file(read: Callable[[Path], T], path: Path) -> T | None:
    """``read(path)``, or None when it failed with a `PFSurveyError` naming ``path``.

    Any other exception propagates (the test fails with its traceback): a reader must turn
    every bad input into the project's own error, with the file in its message.
    """
    try:
        return read(path)
    except PFSurveyError as exc:
        assert str(path) in str(exc), f"error does not name the file: {exc}"
        return None


def _junk_field() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(["", "nan", "inf", "-inf", "1e400", "0x10", "1,5", "--1", "1e", "."]),
        st.text(max_size=8),
        st.integers(min_value=-(10**25), max_value=10**25).map(str),
    )


@st.composite
def mutated_lines(draw, lines: st.SearchStrategy[list[str]], sep: str = "\t") -> bytes:
    """A file of ``lines`` with some damaged: a field dropped, doubled or replaced by junk,
    a line cut short, two lines run together, a junk line or CR line ends."""
    out = list(draw(lines))
    for _ in range(draw(st.integers(0, 4))):
        if not out:
            break
        i = draw(st.integers(0, len(out) - 1))
        fields = out[i].split(sep)
        how = draw(st.sampled_from(["drop", "double", "junk", "cut", "join", "insert"]))
        if how == "drop" and len(fields) > 1:
            del fields[draw(st.integers(0, len(fields) - 1))]
        elif how == "double":
            j = draw(st.integers(0, len(fields) - 1))
            fields.insert(j, fields[j])
        elif how == "junk":
            fields[draw(st.integers(0, len(fields) - 1))] = draw(_junk_field())
        elif how == "cut":
            s = sep.join(fields)
            fields = [s[: draw(st.integers(0, len(s)))]]
        elif how == "join" and i + 1 < len(out):
            fields = (out[i] + out.pop(i + 1)).split(sep)
        elif how == "insert":
            out.insert(i, draw(st.text(max_size=30)))
            continue
        out[i] = sep.join(fields)
    eol = draw(st.sampled_from(["\n", "\n", "\r\n"]))
    return eol.join(out).encode("utf-8", errors="surrogatepass") + draw(
        st.sampled_from([b"", b"\n", b"\xff"])
    )


_scalar = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)


def toml_values() -> st.SearchStrategy[Any]:
    """What a TOML key can hold and `dumps_toml` writes: scalars, lists of scalars."""
    return st.one_of(_scalar, st.lists(_scalar, max_size=3))


def toml_tables(max_leaves: int = 6) -> st.SearchStrategy[dict[str, Any]]:
    """Tables of `toml_values`, nested one level."""
    keys = st.text(st.characters(codec="ascii", categories=["L", "N"]), min_size=1, max_size=6)
    return st.dictionaries(
        keys,
        st.one_of(toml_values(), st.dictionaries(keys, toml_values(), max_size=2)),
        max_size=max_leaves,
    )


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("prop")


def _fresh(workdir: Path) -> Path:
    return Path(tempfile.mkdtemp(dir=workdir))


# ------------------------------------------------------------------ walk.toml

_ids = st.text(st.sampled_from("abF1_.-/ "), min_size=0, max_size=5)
_walk_values = {
    "id": st.one_of(_ids, toml_values()),
    "floor": st.one_of(_ids, toml_values()),
    "start_x_m": toml_values(),
    "start_y_m": toml_values(),
    "start_heading_rad": toml_values(),
    "start_room": toml_values(),
    "truth_kind": st.one_of(st.sampled_from(TRUTH_KINDS), toml_values()),
    "source": toml_values(),
    "extra": st.one_of(toml_values(), toml_tables()),
}


@st.composite
def walk_docs(draw) -> dict[str, Any]:
    keys = draw(st.sets(st.sampled_from(sorted(_walk_values) + ["bogus", "start_x"])))
    keys |= draw(st.sets(st.sampled_from(["id", "floor", "start_x_m", "start_y_m"])))
    return {k: draw(_walk_values.get(k, toml_values())) for k in sorted(keys, key=str)}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@FAST
@given(doc=walk_docs())
def test_walk_toml_loads_its_values_or_names_the_file(workdir, doc):
    p = _fresh(workdir) / "walk.toml"
    p.write_text(dumps_toml(doc))
    m = loads_or_names_file(read_walk_toml, p)
    if m is None:
        return
    assert set(doc) <= set(WALK_TOML_KEYS)
    assert (m.id, m.floor) == (doc["id"], doc["floor"])
    for key in ("start_x_m", "start_y_m"):
        assert _is_number(doc[key]) and getattr(m, key) == float(doc[key])
    h = doc.get("start_heading_rad")
    assert (h is None and m.start_heading_rad is None) or (
        _is_number(h) and m.start_heading_rad == float(h)
    )
    assert m.truth_kind == doc.get("truth_kind")
    assert m.truth_kind in (None, *TRUTH_KINDS)
    assert m.start_room == doc.get("start_room") and m.source == doc.get("source", "unknown")
    assert _nan_equal(m.extra, doc.get("extra", {}))


_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@FAST
@given(
    meta=st.builds(
        WalkMeta,
        id=st.from_regex(r"\A[A-Za-z0-9_-]{1,8}\Z"),
        floor=st.from_regex(r"\A[A-Za-z0-9_-]{1,4}\Z"),
        start_x_m=_finite,
        start_y_m=_finite,
        start_heading_rad=st.none() | _finite,
        start_room=st.none() | st.text(max_size=10),
        truth_kind=st.none() | st.sampled_from(TRUTH_KINDS),
        source=st.text(max_size=6),
        extra=toml_tables(3).map(
            lambda d: {k: v for k, v in d.items() if not (isinstance(v, float) and math.isnan(v))}
        ),
    )
)
def test_walk_toml_round_trips(workdir, meta):
    p = _fresh(workdir) / "walk.toml"
    write_walk_toml(p, meta)
    got = read_walk_toml(p)
    assert _nan_equal(got.extra, meta.extra)
    assert got.__dict__ | {"extra": None} == meta.__dict__ | {"extra": None}


def _nan_equal(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_nan_equal(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(map(_nan_equal, a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@FAST
@given(text=st.text(max_size=200))
def test_walk_toml_from_any_text(workdir, text):
    p = _fresh(workdir) / "walk.toml"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    loads_or_names_file(read_walk_toml, p)


# ------------------------------------------------------------------ building.toml

_floor_ids = st.sampled_from(["F1", "F2", "B1", "../x", "", "F 1"])


@st.composite
def building_docs(draw) -> dict[str, Any]:
    d: dict[str, Any] = {}
    if draw(st.integers(0, 3)):
        d["id"] = draw(st.one_of(st.sampled_from(["b1", "hq", "a/b", ".."]), toml_values()))
    d["floors"] = draw(st.one_of(st.lists(_floor_ids, max_size=3), toml_values()))
    if draw(st.booleans()):
        walk = st.fixed_dictionaries(
            {"id": st.sampled_from(["w1", "w2", "w/3"]), "floor": _floor_ids},
            optional={"device": toml_values(), "floorr": toml_values()},
        )
        d["walks"] = draw(st.one_of(st.lists(walk, min_size=1, max_size=3), toml_values()))
    if draw(st.booleans()):
        d["north_deg"] = draw(
            st.one_of(st.dictionaries(_floor_ids, toml_values(), max_size=2), toml_values())
        )
    if draw(st.booleans()):
        d["georef"] = draw(st.one_of(toml_tables(2), toml_values()))
    if draw(st.booleans()):
        d[draw(st.sampled_from(["walk", "floor", "extra"]))] = draw(toml_values())
    return d


@FAST
@given(doc=building_docs())
def test_building_toml_loads_its_values_or_names_the_file(workdir, doc):
    bdir = _fresh(workdir)
    (bdir / "building.toml").write_text(dumps_toml(doc))
    for f in ("F1", "F2", "B1"):
        fp = bdir / "floors" / f / "floorplan.geojson"
        fp.parent.mkdir(parents=True)
        fp.write_text("{}")
    m = loads_or_names_file(lambda path: read_building(path.parent), bdir / "building.toml")
    if m is None:
        return
    assert set(doc) <= set(BUILDING_TOML_KEYS)
    assert m.id == doc["id"] and list(m.floors) == doc["floors"]
    assert list(m.walks) == [(w["id"], w["floor"]) for w in doc.get("walks", [])]
    for w in doc.get("walks", []):
        assert set(w) <= {"id", "floor"}
    for f, v in doc.get("north_deg", {}).items():
        assert _is_number(v) and m.north_of(f) == float(v)


# ------------------------------------------------------------------ ILC20 trace

_t0 = 1_574_559_495_000


def _fmt(x: float) -> str:
    return repr(float(x))


@st.composite
def ilc_lines(draw) -> list[str]:
    """A well-formed ILC20 trace: header, a waypoint, accel and gyro (and maybe WiFi)."""
    n = draw(st.integers(1, 12))
    steps = draw(st.lists(st.integers(1, 40), min_size=n, max_size=n))
    t = _t0 + np.cumsum(steps)
    vals = st.floats(-50, 50, allow_nan=False)
    out = ["#\tstartTime:1574559495255", "#\tSiteID:abc\tFloorName:F1"]
    out.append(f"{_t0}\tTYPE_WAYPOINT\t{_fmt(draw(vals))}\t{_fmt(draw(vals))}")
    for ti in t:
        for ty in ("TYPE_ACCELEROMETER", "TYPE_GYROSCOPE"):
            xyz = "\t".join(_fmt(draw(vals)) for _ in range(3))
            out.append(f"{ti}\t{ty}\t{xyz}\t3")
        if draw(st.booleans()):
            rssi, f = draw(st.integers(-100, -20)), draw(st.sampled_from([2412, 5180]))
            out.append(f"{ti}\tTYPE_WIFI\tnet\taa:bb:cc:00:00:0{ti % 10}\t{rssi}\t{f}\t{ti - 5}")
        if draw(st.booleans()):
            out.append(f"{ti}\tTYPE_BEACON\tx\ty")
    return out


def _check_trace(tr) -> None:
    for key in ("accel", "gyro"):
        t, xyz = getattr(tr, key)
        assert t.dtype == np.int64 and (np.diff(t) > 0).all()
        assert xyz.shape == (t.size, 3) and np.isfinite(xyz).all()
    assert np.isfinite(tr.wifi["rssi_dbm"].to_numpy(float)).all()
    assert np.isfinite(tr.waypoints[["x_m", "y_m"]].to_numpy(float)).all()


@FAST
@given(lines=ilc_lines())
def test_ilc_trace_reads_back_what_was_written(workdir, lines):
    p = _fresh(workdir) / "trace.txt"
    p.write_text("\n".join(lines) + "\n")
    tr = read_trace(p)
    _check_trace(tr)
    want = [ln.split("\t") for ln in lines if "\tTYPE_ACCELEROMETER\t" in ln]
    assert tr.accel[0].tolist() == [int(r[0]) for r in want]
    assert tr.accel[1].tolist() == [[float(x) for x in r[2:5]] for r in want]
    assert tr.n_bad == 0


@settings(FAST, max_examples=120)
@given(raw=mutated_lines(ilc_lines()))
@example(  # found by this test: a header line run into a record (the fast tokeniser took it
    # for a header; the exact one for a malformed record)
    raw=b"#\tstartTime:1574559495255\n#1574559495000\tTYPE_WAYPOINT\t0.0\t0.0\n"
    b"1574559495001\tTYPE_ACCELEROMETER\t0.0\t0.0\t0.0\t3\n"
    b"1574559495001\tTYPE_GYROSCOPE\t0.0\t0.0\t0.0\t3"
)
def test_ilc_trace_damaged_loads_checked_or_names_the_file(workdir, raw):
    p = _fresh(workdir) / "trace.txt"
    p.write_bytes(raw)
    tr = loads_or_names_file(lambda q: read_trace(q, max_bad_line_share=0.5), p)
    if tr is not None:
        _check_trace(tr)
    fast = records_fast(raw)
    if fast is not None:  # the fast tokeniser, where it accepts a file, agrees with the exact one
        header, parsed, skipped, _, n_data = fast
        sheader, sparsed, sskipped, bad, _, sn_data = records_slow(raw)
        assert not bad and n_data == sn_data and skipped == sskipped
        for ty, (t, v, *_rest) in parsed.items():
            assert np.array_equal(t, sparsed[ty][0])
            assert np.array_equal(v, sparsed[ty][1], equal_nan=True)


@FAST
@given(raw=st.binary(max_size=300))
def test_ilc_trace_from_any_bytes(workdir, raw):
    p = _fresh(workdir) / "trace.txt"
    p.write_bytes(raw)
    tr = loads_or_names_file(read_trace, p)
    if tr is not None:
        _check_trace(tr)


def test_a_start_waypoint_run_into_a_header_line_is_not_skipped(workdir):
    """The fast tokeniser used to take ``#...TAB TYPE_WAYPOINT...`` for a header line and
    start the walk silently at the second waypoint."""
    from pfsurvey.errors import InputError

    p = _fresh(workdir) / "trace.txt"
    lines = ["#\tstartTime:1574559495255", "#1574559495000\tTYPE_WAYPOINT\t1.0\t2.0"]
    lines += [
        f"{_t0 + 10 + i}\tTYPE_{s}\t0.0\t0.0\t9.8\t3"
        for i in range(3)
        for s in ("ACCELEROMETER", "GYROSCOPE")
    ]
    lines.append(f"{_t0 + 20}\tTYPE_WAYPOINT\t5.0\t6.0")
    p.write_text("\n".join(lines) + "\n")
    assert records_fast(p.read_bytes()) is None
    with pytest.raises(InputError, match="first TYPE_WAYPOINT record .* malformed"):
        read_trace(p, max_bad_line_share=0.5)
