"""What a surveyor-tapped end position would be worth to PF2 on ILC20 (a diagnostic, issue 12).

    python -W ignore benchmarks/diagnostics/end_tap_value.py [--floors site1/F1 site2/F8]
        [--data DIR | $PFSURVEY_ILC20] [--work DIR] [--sigma 1.0]

walk.toml has no end position today. This asks what one would give: each walk's own last
waypoint stands in for a tap the surveyor would make at the end, with ``--sigma`` m of tap
error. PF2 then weighs its particles at the step nearest that time (at most the
second-to-last step, so that the weight reaches the resampling the pruning smoother
follows) by ``exp(-d^2 / 2 sigma^2)``. The scores leave the tapped waypoint out, because it
is an input here.

How: the pipeline runs in this process (sync scheduler, a fresh artefact root under
``--work``, the default config), with `pfsurvey.tasks.pf2.run_pf2` and
`pfsurvey.filters.compass_hook.compass_hook_from_config` wrapped, so the pf2 stage runs
as it does in production plus this one weight. Nothing of the package is changed. The
baseline is the same run without the wrappers, in `accuracy_real.py`'s artefact root
(``--work/A-<site>-<floor>``), so a ``--work`` shared with it finds the baseline cached.

Superseded (issue 22): the pipeline now weighs check-ins itself (walks/<walk>/checkins.parquet,
`pfsurvey.filters.checkin_hook`); ``checkin_density.py DATA --modes end`` measures the same
end tap through ingest and the pf2 stage, with no wrapping. This script stays as the record of
the issue-12 figure.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

import pfsurvey.filters.compass_hook as compass_hook
import pfsurvey.tasks.pf2 as pf2_stage
from benchmarks.common.artefacts import Role, final_stage, read_role, role_records
from benchmarks.common.data import ILC20, add_data_argument, data_dir
from pfsurvey.config import load_config
from pfsurvey.filters.model import WeightTerm
from pfsurvey.io.building import read_truth, read_walk_toml
from pfsurvey.io.ilc import import_ilc
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.trajectory_accuracy import trajectory_errors


class EndTapHook(WeightTerm):
    """A step hook: at step-table row ``row``, the Gaussian of the distance to (x, y)."""

    def __init__(self, row: int, x: float, y: float, sigma_m: float):
        self.row, self.x, self.y, self.inv2s2 = row, x, y, 0.5 / sigma_m**2

    def active(self, t: int) -> bool:
        return t == self.row

    def weight(self, t, parent, x0, y0, x, y, theta) -> np.ndarray:
        d2 = (np.asarray(x, float) - self.x) ** 2 + (np.asarray(y, float) - self.y) ** 2
        if t != self.row:
            return np.ones(d2.size)
        return np.exp(-(d2 - d2.min()) * self.inv2s2)  # relative: no underflow far away


@contextmanager
def end_taps(bdir: Path, sigma_m: float):
    """Within the block, every PF2 run of a walk of ``bdir`` gets its `EndTapHook`."""
    taps = {}
    for wd in sorted((bdir / "walks").iterdir()):
        meta, tr = read_walk_toml(wd / "walk.toml"), read_truth(wd / "truth.parquet")
        key = (round(meta.start_x_m, 4), round(meta.start_y_m, 4))  # the stage passes x0, y0
        taps[key] = (
            float(tr["t_ms"].iloc[-1]),
            float(tr["x_m"].iloc[-1]),
            float(tr["y_m"].iloc[-1]),
        )
    with tapped_pf2(taps, sigma_m):
        yield


@contextmanager
def tapped_pf2(taps: dict[tuple[float, float], tuple[float, float, float]], sigma_m: float):
    """Within the block, a PF2 run whose start is a key of ``taps`` (x0, y0 rounded to
    0.1 mm, as the stage passes them) weighs its tap ``(t_ms, x_m, y_m)`` with an
    `EndTapHook` of ``sigma_m`` at the step nearest the tap's time."""
    current: dict[str, EndTapHook | None] = {"hook": None}
    run_pf2, factory = pf2_stage.run_pf2, compass_hook.compass_hook_from_config

    def tapped_run_pf2(steps, fp, cfg, rng, **kw):
        tap = taps.get((round(kw["x0"], 4), round(kw["y0"], 4)))
        t = steps["t_ms"].to_numpy(float)
        current["hook"] = None
        if tap is not None and t.size > 3:
            row = int(np.clip(np.searchsorted(t, tap[0]), 1, t.size - 2))
            current["hook"] = EndTapHook(row, tap[1], tap[2], sigma_m)
        return run_pf2(steps, fp, cfg, rng, **kw)

    def tapped_factory(cfg, compass):
        c, h = factory(cfg, compass), current["hook"]
        return c if h is None else (h if c is None else compass_hook.HookChain(c, h))

    pf2_stage.run_pf2, compass_hook.compass_hook_from_config = tapped_run_pf2, tapped_factory
    try:
        yield
    finally:
        pf2_stage.run_pf2, compass_hook.compass_hook_from_config = run_pf2, factory


def scores(bdir: Path, art: Path, records: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """PF2 errors at the waypoints (m): without each walk's last waypoint, and all of them."""
    some, every = [], []
    for r in role_records(records, Role.TRAJECTORY):
        est = read_role(art, r, Role.TRAJECTORY)
        tr = read_truth(bdir / "walks" / r["walk"] / "truth.parquet")
        e = trajectory_errors(est, tr, "waypoints")
        every.append(e)
        tapped = e.size and tr["t_ms"].iloc[-1] <= est["t_ms"].iloc[-1]  # the last one is in
        some.append(e[:-1] if tapped else e)
    return np.concatenate(some), np.concatenate(every)


def _p(a: np.ndarray) -> str:
    return " / ".join(f"{v:.2f}" for v in np.percentile(a, [50, 90]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    add_data_argument(ap, ILC20)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--sigma", type=float, default=1.0, help="tap error, m")
    a = ap.parse_args()
    a.data = data_dir(a.data, ILC20)
    work = a.work or Path(tempfile.mkdtemp(prefix="pfs-end-tap-"))
    print(
        f"# PF2 with an end tap (sigma {a.sigma:g} m), ILC20, default config\n\n"
        "| floor | walks | PF2 p50 / p90 m, last waypoint left out | with the end tap | "
        "all waypoints: PF2 | with the end tap |\n|---|---|---|---|---|---|"
    )
    for fl in a.floors:
        floor_dir = a.data / fl
        bdir = work / f"B-{floor_dir.parent.name}-{floor_dir.name}"
        if not (bdir / "building.toml").exists():
            import_ilc(floor_dir, bdir)
        base_art = work / f"A-{floor_dir.parent.name}-{floor_dir.name}"
        base = run_pipeline(
            [bdir],
            base_art,
            config=load_config(),
            scheduler="sync",
            stages=[final_stage()],
        )
        with end_taps(bdir, a.sigma):
            tap = run_pipeline(
                [bdir],
                work / f"tap-{a.sigma:g}-{bdir.name}",
                config=load_config(),
                scheduler="sync",
                stages=[final_stage()],
            )
        b_some, b_all = scores(bdir, base_art, base.records)
        t_some, t_all = scores(bdir, work / f"tap-{a.sigma:g}-{bdir.name}", tap.records)
        n = sum(r["stage"] == final_stage() for r in base.records)
        print(f"| {fl} | {n} | {_p(b_some)} | {_p(t_some)} | {_p(b_all)} | {_p(t_all)} |")


if __name__ == "__main__":
    main()
