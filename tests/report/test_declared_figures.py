"""A figure a stage declares (`Figure`) is drawn on its walk's or floor's page: a plugin
stage gets report figures without the report naming it."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from bldfixtures import make_building

from pfsurvey.pipeline import registry
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.registry import TRAJECTORIES, Figure, Score, Table, stage
from pfsurvey.report import write_report


def draw_speed(job) -> dict:
    """A plugin's figure: the walk's speed over time, from its own table."""
    from pfsurvey.report.plotting import plt, save_png

    df = pd.read_parquet(job["tables"]["speed"])
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot(df["t_ms"], df["speed_m_s"])
    save_png(fig, job["out"])
    return {"n": len(df), "unit": job["params"]["unit"], "truth": job["truth"] is not None}


def draw_count(job) -> dict:
    from pfsurvey.report.plotting import plt, save_png

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.bar([0], [int(pd.read_parquet(job["tables"]["rows"])["walks"].iloc[0])])
    save_png(fig, job["out"])
    return {"walks": len(job["paths"])}


@pytest.fixture
def plugin(monkeypatch):
    """The real ingest, a toy published trajectory, and two plugin stages with figures."""
    real = dict(registry.load_all_stages())
    monkeypatch.setattr(registry, "STAGES", {"ingest": real["ingest"]})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())

    @stage("track", version=1, inputs=("ingest",), publish=TRAJECTORIES, scores=(Score("track"),))
    def track(ctx, cfg):
        tr = ctx.read("ingest", "truth")
        return {"track": tr[["t_ms", "x_m", "y_m"]].assign(heading_rad=0.0)}

    @stage(
        "speedo",
        version=1,
        inputs=("track",),
        outputs=(Table("speedo", None, ("t_ms", "speed_m_s"), units={"speed_m_s": "m/s"}),),
        figures=(
            Figure(
                "speed",
                f"{__name__}:draw_speed",
                title="Walking speed",
                caption="Speed along the toy track.",
                tables={"speed": "speedo"},
                params={"unit": "m/s"},
            ),
        ),
    )
    def speedo(ctx, cfg):
        tr = ctx.read("track")
        dt = tr["t_ms"].diff().fillna(1000) / 1000
        v = (tr["x_m"].diff().fillna(0) ** 2 + tr["y_m"].diff().fillna(0) ** 2) ** 0.5 / dt
        return {"speedo": pd.DataFrame({"t_ms": tr["t_ms"], "speed_m_s": v})}

    @stage(
        "tally",
        version=1,
        scope="floor",
        inputs=("track",),
        outputs=("tally",),
        figures=(
            Figure(
                "tally",
                f"{__name__}:draw_count",
                title="Walk tally",
                caption="How many walks the floor has.",
                tables={"rows": "tally"},
                nav="tally",
            ),
        ),
    )
    def tally(ctx, cfg):
        return {"tally": pd.DataFrame({"walks": [len(ctx.refs("track"))]})}


def test_plugin_stages_get_their_figures_on_the_pages(tmp_path, plugin):
    bdir = tmp_path / "b"
    make_building(bdir, walks=("w1", "w2"), bid="toy")
    art = tmp_path / "art"
    assert run_pipeline([bdir], art, scheduler="sync").ok
    write_report(art, workers=1)
    floor = art / "report" / "buildings" / "toy" / "F1"
    for w in ("w1", "w2"):
        assert (floor / "img" / "speed" / f"walk-{w}.png").is_file()
        page = (floor / f"walk-{w}.html").read_text()
        assert "Walking speed" in page and f"img/speed/walk-{w}.png" in page
    assert (floor / "tally.png").is_file()
    page = (floor / "index.html").read_text()
    assert '<h2 id="tally">Walk tally</h2>' in page and 'href="#tally">tally</a>' in page
    assert "How many walks the floor has." in page


def test_a_figure_must_draw_its_own_stages_tables():
    with pytest.raises(ValueError, match="draws tables not in its outputs"):

        @stage(
            "bad_fig",
            version=1,
            outputs=("a",),
            figures=(Figure("x", "m:f", title="t", caption="c", tables={"k": "b"}),),
        )
        def bad(ctx, cfg):  # pragma: no cover - never registered
            return {}

    assert "bad_fig" not in registry.STAGES


def test_outputs_carry_roles_and_units():
    st = registry.get_stage("pf2")
    t = st.table("pf2")
    assert t is not None and t.role == registry.Role.TRAJECTORY
    assert t.column_units()["x_m"] == "m" and t.column_units()["step"] == ""
    assert registry.table_for(registry.Role.TRAJECTORY) == ("pf2", "pf2")
    assert [s for s, _ in registry.tables_for(registry.Role.TRAJECTORY)] == ["pf1", "pf2"]
    assert registry.product_for(registry.Role.MAP) == "maps"
    assert Path(registry.product_for(registry.Role.SURVEY_POINTS) or "").name == "survey_points"


def test_every_declared_figure_names_functions_that_exist():
    """A moved drawing module shows here, not as a figure silently missing from the pages."""
    import importlib

    n = 0
    for scope in ("walk", "floor"):
        for st, fg in registry.declared_figures(scope):
            for spec in filter(None, (fg.draw, fg.html)):
                mod, _, name = spec.partition(":")
                assert callable(getattr(importlib.import_module(mod), name, None)), (st.name, spec)
                n += 1
    assert n >= 6  # gpmap's two, rss90's, positioning's, and two HTML hooks
