"""The report on a small simulated floor: coverage exact against shapely, unvisited rooms
against the walks' truth, tiered warnings, self-contained pages, and a real browser."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import LineString

from pfsurvey.config import load_config
from pfsurvey.floorplan.geojson import read_floorplan
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.store import Manifest
from pfsurvey.report import floor_coverage, walk_notes, walk_warnings, write_report
from pfsurvey.report.browser import Chromium, find_chromium
from pfsurvey.report.checks import CLOSURE_WARN_STEPS
from pfsurvey.report.collect import WalkInfo
from pfsurvey.sim.build import simulate_building

CFG = load_config(sets=["pf2.n_min=2000", "pf2.n_max=4000"])


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("rep")
    bdir, art = root / "B", root / "A"
    simulate_building(
        bdir, 5, floors=1, walks_per_floor=3, duration_s=70.0, rate_hz=100, layout="office"
    )
    # fewer PF2 particles than the paper's: the report, not the filter, is under test
    res = run_pipeline([bdir], art, scheduler="sync", config=CFG)
    assert res.ok, [r["error"] for r in res.failed]
    lines = []
    pages = write_report(art, progress=lines.append, workers=2)
    return {
        "bdir": bdir,
        "art": art,
        "pages": pages,
        "progress": lines,
        "summary": json.loads((art / "report" / "summary.json").read_text()),
    }


def _floor(report):
    b = report["summary"]["buildings"][0]
    return b, b["floors"][0]


def test_coverage_share_is_exact_against_shapely(report):
    b, f = _floor(report)
    geo = read_floorplan(report["bdir"] / "floors" / f["floor"] / "floorplan.geojson")
    trajs = sorted((report["art"] / "trajectories" / b["id"] / f["floor"]).glob("*.parquet"))
    assert len(trajs) == 3
    halo = shapely.union_all(
        [LineString(pd.read_parquet(p)[["x_m", "y_m"]].to_numpy()).buffer(2.0) for p in trajs]
    )
    want = geo.walkable.intersection(halo).area / geo.walkable.area
    assert 0.05 < want < 0.95
    assert f["coverage_share"] == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_unvisited_rooms_are_those_no_truth_enters(report):
    b, f = _floor(report)
    geo = read_floorplan(report["bdir"] / "floors" / f["floor"] / "floorplan.geojson")
    entered = set()
    for w in sorted((report["bdir"] / "walks").iterdir()):
        entered |= set(pd.read_parquet(w / "truth.parquet")["room"].astype(str))
    want = [n for n, r in geo.rooms if n not in entered and r.area >= 1.0]
    assert want, "the simulated walks should leave some rooms unvisited"
    assert f["unvisited_rooms_truth"] == want
    # and the floor page names the rooms no published path entered
    page = (
        report["art"] / "report" / "buildings" / b["id"] / f["floor"] / "index.html"
    ).read_text()
    for r in f["unvisited_rooms"]:
        assert r in page


def test_floor_coverage_small_cases():
    from shapely.geometry import box

    walk = box(0, 0, 10, 4)
    rooms = [("a", box(0, 0, 5, 4)), ("b", box(5, 0, 10, 4))]
    cov = floor_coverage(walk, rooms, [np.array([[1.0, 2.0], [3.0, 2.0]])], radius_m=1.0)
    want = walk.intersection(LineString([(1, 2), (3, 2)]).buffer(1.0)).area / 40.0
    assert cov.share == pytest.approx(want, rel=1e-12)
    assert cov.unvisited_rooms == ["b"]
    empty = floor_coverage(walk, rooms, [])
    assert empty.share == 0.0 and empty.unvisited_rooms == ["a", "b"]
    one = floor_coverage(walk, rooms, [np.array([[7.0, 2.0]])], radius_m=1.0)
    assert one.share == pytest.approx(np.pi / 40.0, rel=1e-2) and one.unvisited_rooms == ["a"]


def _manifest(stage, notes):
    return Manifest(
        stage=stage,
        key="k" * 32,
        status="ok",
        tables=(),
        created=0.0,
        elapsed_s=0.1,
        notes=notes,
        identity={},
    )


def _walk(n_closures, recoveries=0, steps_notes=None, quality_notes=None):
    w = WalkInfo("b", "F1", "w", published={"trajectories": Path("w.parquet")})  # as the index says
    for s, notes in (
        ("steps", steps_notes or {}),
        ("closures", {"candidates_valid": n_closures}),
        ("pf2", {"recoveries": recoveries}),
        ("quality", quality_notes or {}),
        ("survey_points", {"readings_in": 100, "readings_out": 40, "readings_stale": 60}),
    ):
        w.stages[s] = {
            "stage": s,
            "status": "cached",
            "manifest": _manifest(s, notes),
            "dir": None,
            "warnings": [],
        }
    return w


def test_warning_thresholds_scale_with_walk_length():
    short = walk_warnings(_walk(0), [], n_steps=40)  # a 30-second walk
    assert not any("closure" in m for _, m in short)
    assert not any(t in ("error", "warning") for t, _ in short)  # stale WiFi is a note
    assert "note" in {t for t, _ in short}
    mid = walk_warnings(_walk(0), [], n_steps=300)
    assert [t for t, m in mid if "closure" in m] == ["note"]
    long = walk_warnings(_walk(0), [], n_steps=CLOSURE_WARN_STEPS + 10)
    assert [t for t, m in long if "closure" in m] == ["warning"]
    assert not any("closure" in m for _, m in walk_warnings(_walk(3), [], n_steps=2000))
    # depletion of the published filter: an error when frequent for the walk's length
    assert [t for t, m in walk_warnings(_walk(3, recoveries=1), [], 1000) if "depletion" in m] == [
        "warning"
    ]
    assert [t for t, m in walk_warnings(_walk(3, recoveries=5), [], 300) if "depletion" in m] == [
        "error"
    ]


def test_quality_and_heading_notes_when_present_and_absent():
    v = walk_notes(_walk(1))
    assert v["quality"] is None and v["heading_source"] is None and v["quality_reasons"] == []
    w = _walk(
        1,
        steps_notes={
            "heading_source": "compass",
            "heading_start_deg": 12.5,
            "heading_sigma_deg": 8.0,
            "heading_usable_share": 0.7,
        },
        quality_notes={"quality": "lost", "quality_reasons": ["particles spread over 40 m"]},
    )
    v = walk_notes(w)
    assert v["heading_source"] == "compass" and v["quality"] == "lost"
    assert v["quality_reasons"] == ["particles spread over 40 m"]
    warns = walk_warnings(w, [], n_steps=100)
    assert warns[0][0] == "error" and "particles spread" in warns[0][1]


def test_pages_are_self_contained(report):
    rep = report["art"] / "report"
    pages = report["pages"]
    assert pages[0] == rep / "index.html"
    assert {p.name for p in pages} >= {"index.html", "walk-F1_w01.html"}
    for p in pages:
        text = p.read_text()
        refs = re.findall(r'(?:src|href)="([^"]+)"', text)
        assert refs, p
        for ref in refs:
            assert not re.match(r"^(?:[a-z]+:|/)", ref), f"{p}: non-relative link {ref}"
            target = ref.split("#")[0]
            if target:
                assert (p.parent / target).exists(), f"{p}: broken link {ref}"
    assert report["progress"] and report["progress"][-1].startswith("report:")
    # every walk has its figure; the floor has its overview figures
    fdir = rep / "buildings" / report["summary"]["buildings"][0]["id"] / "F1"
    for name in (
        "plan",
        "walks",
        "coverage",
        "density",
        "confidence",
        "aps",
        "rss90",
        "positioning",
        "error_cdf",
    ):
        assert (fdir / f"{name}.png").stat().st_size > 5000, name
    assert len(list((fdir / "img").glob("walk-*.png"))) == 3


def test_report_header_tells_how_artefacts_were_made(report):
    idx = (report["art"] / "report" / "index.html").read_text()
    assert "How these artefacts were made" in idx and "Stage time when built" in idx
    assert "the defaults except" in idx and "pf2.n_min=2000" in idx  # the config that made them
    # a second, all-cached invocation does not change what the header says was built
    before = (report["art"] / "report" / "summary.json").read_text()
    run_pipeline([report["bdir"]], report["art"], scheduler="sync", config=CFG)
    lines = []
    write_report(report["art"], workers=1, progress=lines.append)
    idx2 = (report["art"] / "report" / "index.html").read_text()
    # nothing changed: every figure is reused, and the figures' numbers with them
    assert any(re.search(r"\b(\d+) of \1 figures unchanged", x) for x in lines), lines[-3:]
    after = json.loads((report["art"] / "report" / "summary.json").read_text())
    assert after["buildings"][0]["floors"] == json.loads(before)["buildings"][0]["floors"]
    created = re.search(r"Created ([^<]+?) \(from the artefact manifests\)", idx).group(1)
    assert created in idx2


def test_real_browser_loads_pages_and_sorts_the_walk_table(report):
    if find_chromium() is None:
        print("SKIPPED: no Chromium on this machine (apt-get install chromium)")
        pytest.skip("no Chromium on this machine (apt-get install chromium)")
    rep = report["art"] / "report"
    fdir = rep / "buildings" / report["summary"]["buildings"][0]["id"] / "F1"
    with Chromium() as br:
        for page in (rep / "index.html", fdir / "index.html", fdir / "walk-F1_w02.html"):
            br.open(page)
            imgs = br.eval(
                "Array.from(document.images).map(i => [i.getAttribute('src'), "
                "i.complete, i.naturalWidth])"
            )
            assert imgs, page
            bad = [i for i in imgs if not (i[1] and i[2] > 0)]
            assert not bad, f"{page}: images not loaded: {bad}"
            assert br.console_errors() == [], page
        br.open(fdir / "index.html")
        heads = br.eval(
            "Array.from(document.querySelectorAll('#walks thead th')).map(h => h.textContent)"
        )
        num, steps_i = heads.index("#") + 1, heads.index("steps") + 1
        col = (
            "Array.from(document.querySelectorAll('#walks tbody tr')).map(r => "
            f"r.cells[{num - 1}].textContent)"
        )
        assert br.eval(col) == ["1", "2", "3"]
        br.click(f"#walks thead th:nth-child({num})")  # ascending
        assert br.eval(col) == ["1", "2", "3"]
        br.click(f"#walks thead th:nth-child({num})")  # descending
        assert br.eval(col) == ["3", "2", "1"]
        steps = (
            "Array.from(document.querySelectorAll('#walks tbody tr')).map(r => "
            f"Number(r.cells[{steps_i - 1}].textContent))"
        )
        br.click(f"#walks thead th:nth-child({steps_i})")
        got = br.eval(steps)
        assert got == sorted(got) and len(set(got)) > 1
        assert br.console_errors() == []


def test_ilc_import_copies_the_floor_image_and_the_plan_draws_over_it(tmp_path):
    import shutil

    from PIL import Image

    from pfsurvey.io.ilc import import_ilc
    from pfsurvey.report.build import _image_extent
    from pfsurvey.report.figures import render

    src = Path(__file__).resolve().parents[1] / "data" / "ilc20" / "site1" / "F1"
    walk = "5dd9e7c59191710006b57065"
    dst = tmp_path / "site1" / "F1"
    (dst / "path_data_files").mkdir(parents=True)
    for name in ("geojson_map.json", "floor_info.json"):
        shutil.copy(src / name, dst / name)
    shutil.copy(src / "path_data_files" / f"{walk}.txt", dst / "path_data_files")
    Image.new("RGBA", (240, 176), (200, 230, 255, 255)).save(dst / "floor_image.png")
    bdir = tmp_path / "B"
    rep = import_ilc(dst, bdir, workers=1)
    assert rep.imported == [walk]
    img = bdir / "floors" / "F1" / "floor_image.png"
    assert img.read_bytes() == (dst / "floor_image.png").read_bytes()
    fp = bdir / "floors" / "F1" / "floorplan.geojson"
    ext = _image_extent(fp)
    assert ext[0] == 0 and ext[1] == pytest.approx(239.8175, abs=0.01)
    out = tmp_path / "walks.png"
    res = render(
        {
            "kind": "floor_walks",
            "out": str(out),
            "floorplan": str(fp),
            "image": str(img),
            "image_extent": ext,
            "paths": [],
            "numbers": {},
        }
    )
    assert res["ok"], res


def test_buildings_outside_the_last_invocation_come_from_the_index(report, tmp_path):
    import shutil

    art = tmp_path / "A"
    shutil.copytree(report["art"], art, ignore=shutil.ignore_patterns("report"))
    run = json.loads((art / "run.json").read_text())
    bid = report["summary"]["buildings"][0]["id"]
    run["tasks"] = [
        t for t in run["tasks"] if t.get("building") != bid
    ]  # another building ran last
    (art / "run.json").write_text(json.dumps(run))
    write_report(art, workers=2)
    summary = json.loads((art / "report" / "summary.json").read_text())
    (b,) = summary["buildings"]
    assert b["id"] == bid and b["source"] == "index"
    f = b["floors"][0]
    assert f["walks"] == 3 and f["published"] == 3
    assert f["coverage_share"] == pytest.approx(_floor(report)[1]["coverage_share"], rel=1e-12)
    idx = (art / "report" / "index.html").read_text()
    assert "from the artefact index" in idx


def test_every_table_has_the_columns_its_stage_declares(report):
    """`Table.columns` (with their units) are what the stages write, in every artefact."""
    import pyarrow.parquet as pq

    from pfsurvey.pipeline import registry

    stages = registry.load_all_stages()
    seen = set()
    for r in json.loads((report["art"] / "run.json").read_text())["tasks"]:
        if not r.get("key") or r["stage"] not in stages:
            continue
        st = stages[r["stage"]]
        d = report["art"] / "cache" / st.name / r["key"][:2] / r["key"]
        for t in st.tables:
            assert t.columns, f"{st.name}.{t.name} declares no columns"
            p = d / f"{t.name}.parquet"
            if p.exists():
                have = pq.read_schema(p).names
                missing = [c for c in t.columns if c not in have]
                assert not missing, f"{st.name}.{t.name} lacks declared {missing}"
                seen.add((st.name, t.name))
    assert len(seen) >= 30  # nearly every table of a full run was checked
