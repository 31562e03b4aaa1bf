"""The report against its artefact root (issue 24): building ids never collide with the
report's own files, a read-only root is one line and exit 2, killed reports' temp folders
are cleared, and the report holds a lease that gc honours."""

from __future__ import annotations

import errno
import os
import socket
import subprocess
import tempfile

import pandas as pd
import pytest
from bldfixtures import make_building
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.registry import TRAJECTORIES, Score, stage
from pfsurvey.report import write_report


@pytest.fixture
def toy(monkeypatch):
    """The real ingest and a toy published, scored trajectory (truth + 1 m): a report
    in seconds."""
    real = dict(registry.load_all_stages())
    monkeypatch.setattr(registry, "STAGES", {"ingest": real["ingest"]})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())

    @stage(
        "track",
        version=1,
        scope="walk",
        inputs=("ingest",),
        config="steps",
        publish=TRAJECTORIES,
        scores=(Score("track"),),
    )
    def track(ctx, cfg):
        tr = ctx.read("ingest", "truth")
        return {
            "track": pd.DataFrame(
                {"t_ms": tr["t_ms"], "x_m": tr["x_m"], "y_m": tr["y_m"] + 1.0, "heading_rad": 0.0}
            )
        }


def _root(tmp_path, ids=("index.html", "beta")):
    bdirs = []
    for i, bid in enumerate(ids):
        bdir = tmp_path / f"b{i}"
        make_building(bdir, walks=("w1",), bid=bid)
        bdirs.append(bdir)
    art = tmp_path / "art"
    assert run_pipeline(bdirs, art, scheduler="sync").ok
    return art


def test_a_building_named_like_a_report_file_gets_its_own_pages(tmp_path, toy):
    art = _root(tmp_path, ("index.html", "summary.json", "beta"))
    pages = write_report(art, workers=1)
    rep = art / "report"
    assert pages[0] == rep / "index.html" and pages[0].is_file()
    assert (rep / "summary.json").is_file()
    for bid in ("index.html", "summary.json", "beta"):
        floor = rep / "buildings" / bid / "F1"
        assert (floor / "index.html").is_file() and (floor / "walk-w1.html").is_file()
        assert f'href="buildings/{bid}/F1/index.html"' in pages[0].read_text()
        # the breadcrumbs lead back to the report's index
        assert 'href="../../../index.html"' in (floor / "walk-w1.html").read_text()
    r = CliRunner().invoke(app, ["report", str(art), "-q", "--workers", "1"])
    assert r.exit_code == 0, r.output


def test_report_on_a_read_only_root_is_one_line_and_exit_2(tmp_path, toy, monkeypatch):
    art = _root(tmp_path, ("beta",))
    real = tempfile.mkstemp

    # a read-only root, simulated: the suite may run as root, which chmod does not stop
    def mkstemp(*a, dir=None, **k):
        if dir is not None and str(dir).startswith(str(art)):
            raise OSError(errno.EROFS, "Read-only file system", str(dir))
        return real(*a, dir=dir, **k)

    real_mkdir = os.mkdir

    def mkdir(path, *a, **k):
        if str(path).startswith(str(art)):
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real_mkdir(path, *a, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    monkeypatch.setattr(os, "mkdir", mkdir)
    r = CliRunner().invoke(app, ["report", str(art), "-q"])
    assert r.exit_code == 2, r.output
    assert "Read-only file system" in r.output and str(art) in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (art / "report").exists()


def test_report_clears_killed_reports_temp_folders(tmp_path, toy):
    art = _root(tmp_path, ("beta",))
    p = subprocess.Popen(["true"])
    p.wait()
    dead = [art / f".report-tmp-{p.pid}", art / f".report-old-{p.pid}-{socket.gethostname()}"]
    live = art / f".report-tmp-1-{socket.gethostname()}"  # pid 1 lives
    for d in dead + [live]:
        (d / "x").mkdir(parents=True)
    outside = tmp_path / "outside"
    outside.mkdir()
    os.symlink(outside, art / f".report-tmp-{p.pid}9")  # a link: never followed
    write_report(art, workers=1)
    assert not any(d.exists() for d in dead) and live.exists() and outside.exists()
    assert os.path.islink(art / f".report-tmp-{p.pid}9")


def test_gc_during_a_report_is_refused(tmp_path, toy, monkeypatch):
    from pfsurvey.pipeline.gc import collect_garbage
    from pfsurvey.pipeline.lease import RootBusy
    from pfsurvey.report import build

    art = _root(tmp_path, ("beta",))
    seen = []
    real = build._render

    def render(*a, **k):  # gc while the figures read the cache
        try:
            collect_garbage(art)
            seen.append("gc ran")
        except RootBusy as exc:
            seen.append(str(exc))
        return real(*a, **k)

    monkeypatch.setattr(build, "_render", render)
    write_report(art, workers=1)
    assert len(seen) == 1 and "in use by report" in seen[0], seen
    assert not list((art / "leases").glob("*.json"))
