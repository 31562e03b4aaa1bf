"""import-floorplan on a synthetic IMDF venue: 5 levels x 400 units (issue 23: <= 5 s).

    python benchmarks/speed/bench_floorplan_import.py [--levels 5] [--bands 10] [--repeat 3]

Each level is ``bands`` strips of 2 rows of 19 rooms (5 m x 4 m, office / room / restroom
categories, every 19th a non-walkable ``storage``) either side of a 2 m corridor drawn as two
``walkway`` units: 40 units a band, 400 a level with the default 10 bands. Every room has a
door (an ``opening``) onto the corridor, every 4th room a desk (a ``fixture``). The archive is
written once (a folder, tests/imdf_archive.py's feature helpers); then the whole import
(read, build, write floorplans and building.toml) is timed, and `read_imdf` alone.
Prints a Markdown table (wall-clock and the process's CPU time, which a shared box
inflates less).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))  # the IMDF archive builder of the tests

from imdf_archive import collection, feature, line, rect  # noqa: E402

from pfsurvey.io.floorplan_import import import_floorplan  # noqa: E402
from pfsurvey.io.imdf import read_imdf  # noqa: E402

ROOM_W, ROOM_H, CORR_H, N_ROOMS = 5.0, 4.0, 2.0, 19


def venue_files(n_levels: int, bands: int) -> dict:
    """The archive's documents (file name -> JSON)."""
    W = ROOM_W * N_ROOMS
    band_h = 2 * ROOM_H + CORR_H
    H = band_h * bands
    levels, units, openings, fixtures = [], [], [], []
    cats = ("office", "room", "restroom.female", "office")
    for lv in range(n_levels):
        lid_key = f"level-{lv}"
        levels.append(
            feature(
                "level",
                lid_key,
                rect(0, 0, W, H),
                category="unspecified",
                ordinal=lv,
                outdoor=False,
                name={"en": f"Level {lv}"},
                short_name={"en": f"L{lv}"},
            )
        )
        from imdf_archive import fid

        lid = fid(lid_key)
        k = 0
        for b in range(bands):
            y0 = b * band_h
            yc0, yc1 = y0 + ROOM_H, y0 + ROOM_H + CORR_H
            for half in range(2):
                xa, xb = half * W / 2, (half + 1) * W / 2
                units.append(
                    feature(
                        "unit",
                        f"u{lv}-{b}-c{half}",
                        rect(xa, yc0, xb, yc1),
                        category="walkway",
                        level_id=lid,
                        name={"en": "Corridor"},
                    )
                )
            for side, (ya, yb, ydoor) in enumerate(((y0, yc0, yc0), (yc1, yc1 + ROOM_H, yc1))):
                for i in range(N_ROOMS):
                    xa = i * ROOM_W
                    cat = "storage" if (i + side) % N_ROOMS == 0 else cats[k % len(cats)]
                    units.append(
                        feature(
                            "unit",
                            f"u{lv}-{b}-{side}-{i}",
                            rect(xa, ya, xa + ROOM_W, yb),
                            category=cat,
                            level_id=lid,
                            name={"en": f"{lv}.{b}{side}{i:02d}"},
                        )
                    )
                    openings.append(
                        feature(
                            "opening",
                            f"o{lv}-{b}-{side}-{i}",
                            line(xa + 2.0, ydoor, xa + 3.0, ydoor),
                            category="pedestrian",
                            level_id=lid,
                        )
                    )
                    if k % 4 == 0:
                        fy = ya + 1.0
                        fixtures.append(
                            feature(
                                "fixture",
                                f"f{lv}-{b}-{side}-{i}",
                                rect(xa + 1.0, fy, xa + 2.5, fy + 0.8),
                                category="furniture",
                                level_id=lid,
                            )
                        )
                    k += 1
    venue = feature(
        "venue", "venue", rect(0, 0, W, H), category="businesscampus", name={"en": "Bench Campus"}
    )
    return {
        "manifest.json": {"version": "1.0.0", "language": "en"},
        "venue.geojson": collection([venue]),
        "level.geojson": collection(levels),
        "unit.geojson": collection(units),
        "opening.geojson": collection(openings),
        "fixture.geojson": collection(fixtures),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, default=5)
    ap.add_argument("--bands", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "venue"
        src.mkdir()
        t0 = time.perf_counter()
        files = venue_files(a.levels, a.bands)
        for name, doc in files.items():
            (src / name).write_text(json.dumps(doc))
        t_gen = time.perf_counter() - t0
        n_units = len(files["unit.geojson"]["features"])
        n_open = len(files["opening.geojson"]["features"])
        n_fix = len(files["fixture.geojson"]["features"])
        size = sum(p.stat().st_size for p in src.iterdir())
        full, read, cpu = [], [], []
        rep = None
        for r in range(a.repeat):
            t0 = time.perf_counter()
            read_imdf(src)
            read.append(time.perf_counter() - t0)
            t0, c0 = time.perf_counter(), time.process_time()
            rep = import_floorplan(src, Path(tmp) / f"bld{r}", "imdf")
            full.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        assert rep is not None
    print(
        f"# import-floorplan, synthetic IMDF venue ({platform.python_version()}, "
        f"{platform.machine()})\n"
    )
    print(
        f"{a.levels} levels, {n_units} units, {n_open} openings, {n_fix} fixtures; "
        f"{size / 1e6:.1f} MB of GeoJSON (written in {t_gen:.1f} s)\n"
    )
    print("| step | best s | median s | target |")
    print("|---|---|---|---|")
    full.sort()
    read.sort()
    cpu.sort()
    print(
        f"| read_imdf (parse, check, build floors) | {read[0]:.2f} | {read[len(read) // 2]:.2f} | |"
    )
    print(
        f"| import_floorplan (all, incl. writing) | {full[0]:.2f} | "
        f"{full[len(full) // 2]:.2f} | <= 5 s |"
    )
    print(
        f"| import_floorplan, CPU time of the process | {cpu[0]:.2f} | {cpu[len(cpu) // 2]:.2f} | |"
    )
    f0 = rep.floors[0]
    print(
        f"\nper level: walkable {f0.walkable_m2:.0f} m², {f0.walls} walls, {f0.doors} doors, "
        f"{f0.rooms} rooms, {f0.obstacles} obstacles"
    )


if __name__ == "__main__":
    main()
