"""Floorplans from calibrated images (issue 23): the ILC20 floors' floor_image.png against
their GeoJSON, and the cost of a large image.

    python -W ignore benchmarks/accuracy/floorplan_image.py iou --data DIR [--floors site1/F1 site2/F8]
        [--overlay-dir DIR] [--color ffffff|otsu]
    python -W ignore benchmarks/accuracy/floorplan_image.py pf2 --data DIR --work DIR
        [--floors ...] [--workers 1] [--variants geojson image] [--tag SUFFIX]
        [--set pf2.seed=2 ...]
    python -W ignore benchmarks/accuracy/floorplan_image.py sim --data DIR --work DIR
        [--floor site1/F1] [--seeds 1 2 3 4 5] [--duration 600] [--kinds on office]
    python -W ignore benchmarks/accuracy/floorplan_image.py big [--width 10000 --height 5000]

``iou``: each floor's image (placed by ``--control-points "0,H,0,0;W,0,W_m,H_m"`` with the
extent from floor_info.json, walkable colour white) against the GeoJSON's walkable area:
IoU, areas, walls, time; with ``--overlay-dir`` a PNG of the recovered boundary (red) and
the GeoJSON's (green) over the image.

``pf2``: the same walks run through PF2 with defaults twice, once on the GeoJSON floorplan
(`pfsurvey.io.ilc.import_ilc`) and once with ``floors/<F>/floorplan.geojson`` replaced by the
one imported from the image; each in its own building and artefact directory under
``--work`` (kept: a rerun reuses them), scored at the waypoints by `pfsurvey.trajectory_accuracy`.

``sim``: ``simulate --on`` the floor imported from the image (one walk of ``--duration`` s
per seed, start heading withheld), and the simulated office with the same seeds, each run
through PF2 with defaults: p50/p90 against the dense truth, and the walks with no wrong room
within ±1.5 s (`pfsurvey.trajectory_accuracy`'s ``room_accuracy_door_tol`` = 1).

``big``: a synthetic office plan of ``--width`` x ``--height`` px (walls black on white,
labels) imported in a child process: wall time and peak resident memory (ru_maxrss).

Prints Markdown. ``DIR`` is the folder holding ``site1/F1`` etc.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import filter_methods, final_method, final_stage

ROOT = Path(__file__).resolve().parents[2]


def ilc_calibration(floor_dir: Path):
    """The ILC20 placement of floor_image.png: its extent is floor_info.json's map_info."""
    from PIL import Image

    from pfsurvey.floorplan.image import ImageCalibration

    with Image.open(floor_dir / "floor_image.png") as im:
        w, h = im.size
    mi = json.loads((floor_dir / "floor_info.json").read_text())["map_info"]
    return ImageCalibration.from_control_points(
        [(0, h, 0.0, 0.0), (w, 0, float(mi["width"]), float(mi["height"]))]
    )


def image_floor(floor_dir: Path, color: str = "ffffff"):
    """The floor from its image: walkable colour ``color`` (``otsu``: Otsu's threshold)."""
    from pfsurvey.floorplan.image import parse_color, read_floorplan_image

    return read_floorplan_image(
        floor_dir / "floor_image.png",
        ilc_calibration(floor_dir),
        walkable_color=None if color == "otsu" else parse_color(color),
    )


def overlay(floor_dir: Path, geom, truth, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    cal = ilc_calibration(floor_dir)
    im = np.asarray(Image.open(floor_dir / "floor_image.png").convert("RGBA"))
    h, w = im.shape[:2]
    x0, y0 = cal.to_floor(0, h)
    x1, y1 = cal.to_floor(w, 0)
    fig, ax = plt.subplots(figsize=(12, 12 * h / w))
    ax.imshow(im, extent=(float(x0), float(x1), float(y0), float(y1)))
    for g, c, lw in ((truth.walkable, "g", 1.6), (geom.walkable, "r", 0.7)):
        for p in g.geoms if hasattr(g, "geoms") else [g]:
            for r in [p.exterior, *p.interiors]:
                xs, ys = r.xy
                ax.plot(xs, ys, c, lw=lw)
    ax.set_title(f"{floor_dir.parent.name}/{floor_dir.name}: red from the image, green GeoJSON")
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)


def cmd_iou(args) -> None:
    from pfsurvey.io.ilc_floor import read_ilc_floor

    print(f"walkable pixels: {args.color}\n")
    print("| floor | IoU | image m^2 | GeoJSON m^2 | walls | rooms | import s |")
    print("|---|---|---|---|---|---|---|")
    for fl in args.floors:
        d = args.data / fl
        t0 = time.perf_counter()
        geom, rep = image_floor(d, args.color)
        dt = time.perf_counter() - t0
        truth, _ = read_ilc_floor(d)
        a, b = geom.walkable, truth.walkable
        iou = a.intersection(b).area / a.union(b).area
        print(
            f"| {fl} | {iou:.3f} | {a.area:.0f} | {b.area:.0f} | {rep.walls} | {rep.rooms} "
            f"| {dt:.2f} |"
        )
        for line in rep.lines():
            print(f"<!-- {fl}: {line} -->")
        if args.overlay_dir:
            args.overlay_dir.mkdir(parents=True, exist_ok=True)
            overlay(d, geom, truth, args.overlay_dir / f"{fl.replace('/', '_')}_overlay.png")


def _pooled(ev: dict) -> dict[str, np.ndarray]:
    out: dict[str, list] = {}
    for e in ev["walks"]:
        out.setdefault(e["method"], []).append(e["errors"])
    return {m: np.concatenate(v) for m, v in out.items() if v}


def prepare(floor_dir: Path, bdir: Path, variant: str) -> None:
    """Import the ILC20 floor into ``bdir``; for ``image``, replace its floorplan by the one
    imported from floor_image.png (keeping the GeoJSON's properties, so a re-import of the
    same floor is not refused)."""
    from pfsurvey.floorplan.geojson import read_floorplan, write_geometry
    from pfsurvey.io.building import floor_dir as building_floor_dir
    from pfsurvey.io.building import read_building
    from pfsurvey.io.ilc import import_ilc

    import_ilc(floor_dir, bdir, workers=1, scheduler="sync")
    if variant == "image":
        meta = read_building(bdir)
        fp = building_floor_dir(bdir, meta.floors[0]) / "floorplan.geojson"
        old = read_floorplan(fp).properties
        geom, _ = image_floor(floor_dir)
        write_geometry(fp, geom, {**old, **geom.properties, "source": "image"})


def cmd_pf2(args) -> None:
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.trajectory_accuracy import evaluate

    args.work.mkdir(parents=True, exist_ok=True)
    print("| floor | floorplan | walks | PF2 p50 m | PF2 p90 m | PF1 p50 / p90 m | run s |")
    print("|---|---|---|---|---|---|---|")
    for fl in args.floors:
        d = args.data / fl
        tag = fl.replace("/", "-")
        for variant in args.variants:
            # the tag names another image setting, or with --set another pipeline config
            name = variant + (args.tag if variant == "image" or args.sets else "")
            bdir = args.work / f"B-{name}-{tag}"
            art = args.work / f"A-{name}-{tag}"
            if not (bdir / "building.toml").exists():
                prepare(d, bdir, variant)
            t0 = time.perf_counter()
            run_pipeline(
                [bdir],
                art,
                config=load_config(sets=args.sets),
                scheduler="processes" if args.workers > 1 else "sync",
                workers=args.workers,
                stages=[final_stage()],
            )
            wall = time.perf_counter() - t0
            ev = evaluate(art, keep_errors=True)
            e = _pooled(ev)
            n = len({w["walk"] for w in ev["walks"]})
            first, final = filter_methods()[0], final_method()
            p2, p1 = e.get(final, np.zeros(1)), e.get(first, np.zeros(1))
            print(
                f"| {fl} | {variant} | {n} | {np.percentile(p2, 50):.2f} | "
                f"{np.percentile(p2, 90):.2f} | {np.percentile(p1, 50):.2f} / "
                f"{np.percentile(p1, 90):.2f} | {wall:.0f} |",
                flush=True,
            )


def cmd_sim(args) -> None:
    """simulate --on the image-imported floor against the simulated office, same seeds."""
    from pfsurvey.config import load_config
    from pfsurvey.floorplan.geojson import write_floorplan
    from pfsurvey.io.building import BuildingMeta, write_building_toml
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.trajectory_accuracy import evaluate

    args.work.mkdir(parents=True, exist_ok=True)
    d = args.data / args.floor
    tag = args.floor.replace("/", "-")
    src = args.work / f"B-imgfloor-{tag}"
    if not (src / "building.toml").exists():
        geom, _ = image_floor(d)
        fid = d.name
        write_floorplan(
            src / "floors" / fid / "floorplan.geojson",
            geom.walkable,
            geom.walls,
            rooms=geom.rooms,
            obstacles=geom.obstacles,
            properties={**geom.properties, "floor": fid},
        )
        write_building_toml(src, BuildingMeta(id=f"{tag}-image", floors=(fid,), walks=()))
    print(
        "| floor | seeds | walks x s | PF2 p50 m | PF2 p90 m | walks without a wrong room "
        "(±1.5 s) | sim s | run s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for kind in args.kinds:
        bdirs = []
        t0 = time.perf_counter()
        for seed in args.seeds:
            b = args.work / f"S-{kind}-{tag}-{seed}-{int(args.duration)}"
            if not (b / "building.toml").exists():
                if kind == "on":
                    simulate_building(b, seed, walks_per_floor=1, duration_s=args.duration, on=src)
                else:
                    simulate_building(
                        b,
                        seed,
                        floors=1,
                        walks_per_floor=1,
                        duration_s=args.duration,
                        layout="office",
                    )
            bdirs.append(b)
        t_sim = time.perf_counter() - t0
        art = args.work / f"A-sim-{kind}-{tag}-{int(args.duration)}"
        t0 = time.perf_counter()
        run_pipeline(
            bdirs,
            art,
            config=load_config(),
            scheduler="processes" if args.workers > 1 else "sync",
            workers=args.workers,
            stages=[final_stage()],
        )
        wall = time.perf_counter() - t0
        ev = evaluate(art, keep_errors=True)
        pf2 = [e for e in ev["walks"] if e["method"] == final_method()]
        err = np.concatenate([e["errors"] for e in pf2])
        clean = sum(1 for e in pf2 if (e.get("room_accuracy_door_tol") or 0) >= 1.0)
        name = f"{args.floor} image, simulate --on" if kind == "on" else "office (simulated)"
        print(
            f"| {name} | {','.join(map(str, args.seeds))} | {len(pf2)} x {args.duration:g} "
            f"| {np.percentile(err, 50):.2f} | {np.percentile(err, 90):.2f} | "
            f"{clean} / {len(pf2)} | {t_sim:.0f} | {wall:.0f} |",
            flush=True,
        )


def draw_big(path: Path, width: int, height: int) -> None:
    """A synthetic plan: rooms of 200 px in a grid, 4 px black walls, door gaps, labels."""
    from PIL import Image, ImageDraw

    im = Image.new("L", (width, height), 255)
    dr = ImageDraw.Draw(im)
    step = 200
    dr.rectangle([20, 20, width - 21, height - 21], outline=0, width=4)
    for x in range(20 + step, width - 20, step):
        dr.line([(x, 20), (x, height - 21)], fill=0, width=4)
    for y in range(20 + step, height - 20, step):
        dr.line([(20, y), (width - 21, y)], fill=0, width=4)
    # a door gap of 30 px in every vertical and horizontal wall piece
    for x in range(20 + step, width - 20, step):
        for y in range(20 + step // 2, height - 20, step):
            dr.rectangle([x - 3, y - 15, x + 3, y + 15], fill=255)
    for y in range(20 + step, height - 20, step):
        for x in range(20 + step // 2, width - 20, step):
            dr.rectangle([x - 15, y - 3, x + 15, y + 3], fill=255)
            dr.text((x - 20, y - 60), "Room", fill=0)
    im.save(path)


def child_big(path: str) -> None:
    from PIL import Image

    from pfsurvey.floorplan.image import ImageCalibration, read_floorplan_image

    with Image.open(path) as im:
        w, h = im.size
    cal = ImageCalibration.from_scale(0.02, (0, h), 0.0)
    t0, c0 = time.perf_counter(), time.process_time()
    geom, rep = read_floorplan_image(path, cal)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        json.dumps(
            {"s": dt, "cpu_s": cpu, "rss_mb": rss, "walls": rep.walls, "m2": rep.walkable_m2}
        )
    )


def cmd_big(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "big.png"
        draw_big(p, args.width, args.height)
        base = subprocess.run(
            [
                sys.executable,
                "-c",
                "import resource, pfsurvey.floorplan.image, PIL.Image, "
                "skimage.measure, skimage.filters, scipy.ndimage; "
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)",
            ],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONPATH": str(ROOT)},
        )
        out = subprocess.run(
            [sys.executable, __file__, "_child_big", str(p)],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONPATH": str(ROOT)},
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        load = os.getloadavg()[0]
        print(
            "| image | import wall s | CPU s | peak RSS MB (imports alone) | walls | walkable m^2 "
            "| load |"
        )
        print("|---|---|---|---|---|---|---|")
        print(
            f"| {args.width} x {args.height} px, 0.02 m/px, Otsu | {r['s']:.2f} | "
            f"{r['cpu_s']:.2f} | {r['rss_mb']:.0f} ({float(base.stdout):.0f}) | {r['walls']} "
            f"| {r['m2']:.0f} | {load:.1f} |"
        )


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "_child_big":
        child_big(sys.argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("iou")
    a.add_argument("--data", type=Path, required=True)
    a.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    a.add_argument("--overlay-dir", type=Path, default=None)
    a.add_argument("--color", default="ffffff", help="walkable colour, or otsu")
    b = sub.add_parser("pf2")
    b.add_argument("--data", type=Path, required=True)
    b.add_argument("--work", type=Path, required=True)
    b.add_argument("--floors", nargs="*", default=["site2/F8", "site1/F1"])
    b.add_argument("--workers", type=int, default=1)
    b.add_argument("--variants", nargs="*", default=["geojson", "image"])
    b.add_argument("--set", dest="sets", action="append", default=[], help="section.key=value")
    b.add_argument(
        "--tag", default="", help="suffix of the image variant's directories (another setting)"
    )
    e = sub.add_parser("sim")
    e.add_argument("--data", type=Path, required=True)
    e.add_argument("--work", type=Path, required=True)
    e.add_argument("--floor", default="site1/F1")
    e.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    e.add_argument("--duration", type=float, default=600.0)
    e.add_argument("--workers", type=int, default=1)
    e.add_argument("--kinds", nargs="*", default=["on", "office"])
    c = sub.add_parser("big")
    c.add_argument("--width", type=int, default=10000)
    c.add_argument("--height", type=int, default=5000)
    args = ap.parse_args()
    {"iou": cmd_iou, "pf2": cmd_pf2, "sim": cmd_sim, "big": cmd_big}[args.cmd](args)


if __name__ == "__main__":
    main()
