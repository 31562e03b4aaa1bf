"""The CLI's tool commands outside the pipeline: ``locate``, ``floor``, ``import-ilc``, ``simulate``.

`register_tool_commands` adds them to the CLI."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from pfsurvey.cli.common import (
    AddressOpt,
    ConfigOpt,
    SetOpt,
    bdir_and_art,
    config_or_exit,
    fail,
    ids_or_exit,
    setup_logging,
)
from pfsurvey.errors import PFSurveyError

__all__ = ["register_tool_commands"]


def register_tool_commands(app: typer.Typer) -> None:
    """Add the tool commands to ``app``."""

    @app.command("locate")
    def locate_cmd(
        bdir: Path = typer.Argument(
            ..., help="Building directory of the walk (ART BDIR also accepted).", metavar="BDIR"
        ),
        art: Path = typer.Argument(..., help="Artefact root holding the maps.", metavar="ART"),
        walk: str = typer.Option(..., "--walk", help="Walk whose WiFi scans to position."),
        floor: str | None = typer.Option(None, "--floor", help="Map floor (default: the walk's)."),
        out_file: Path | None = typer.Option(None, "--out", help="Write a Parquet table."),
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """One-shot positioning of a walk's WiFi scans on a floor's map: t_ms, x_m, y_m."""
        from pfsurvey.pipeline.locate import locate_walk

        bdir, art = bdir_and_art(bdir, art)
        ids_or_exit("--walk", "walk", walk)
        ids_or_exit("--floor", "floor", floor)
        cfg = config_or_exit(config, sets)
        try:
            df = locate_walk(art, bdir, walk, floor, cfg)
        except PFSurveyError as exc:
            fail(exc)
        if out_file is not None:
            from pfsurvey.io.building import write_table

            write_table(out_file, df, units={"t_ms": "ms", "x_m": "m", "y_m": "m"})
            typer.echo(f"{len(df)} scans located -> {out_file}", err=True)
        else:
            typer.echo(df.to_csv(index=False), nl=False)
        if "error_m" in df and len(df):
            typer.echo(
                f"error vs truth: p50 {df['error_m'].quantile(0.5):.2f} m, "
                f"p90 {df['error_m'].quantile(0.9):.2f} m",
                err=True,
            )

    @app.command("floor")
    def floor_cmd(
        bdir: Path = typer.Argument(
            ..., help="Building directory of the walk (ART BDIR also accepted).", metavar="BDIR"
        ),
        art: Path = typer.Argument(
            ..., help="Artefact root holding the fingerprint database.", metavar="ART"
        ),
        walk: str = typer.Option(..., "--walk", help="Walk whose WiFi scans to classify."),
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """Which floor each WiFi scan of a walk was taken on (against the building's maps)."""
        from pfsurvey.io.building import read_building, read_wifi, walk_dir
        from pfsurvey.maps.floorclass import classify_floors, maps_from_database
        from pfsurvey.pipeline.fingerprint_db import MAPS_TABLE, read_database

        bdir, art = bdir_and_art(bdir, art)
        ids_or_exit("--walk", "walk", walk)
        cfg = config_or_exit(config, sets)
        try:
            meta = read_building(bdir)
            maps = maps_from_database(read_database(art)[MAPS_TABLE], meta.id)
            wifi = read_wifi(walk_dir(bdir, walk) / "wifi.parquet")
        except (PFSurveyError, FileNotFoundError, KeyError) as exc:
            fail(exc)
        res = classify_floors(
            maps,
            wifi,
            cfg.gpmap.unheard_dbm,
            cfg.locate.unheard_std_db,
            cfg.survey_points.max_age_ms,
        )
        typer.echo(res.to_csv(index=False), nl=False)
        if len(res):
            top = res["floor"].value_counts()
            typer.echo(
                f"{len(res)} scans; most on floor {top.index[0]} ({top.iloc[0] / len(res):.0%})",
                err=True,
            )

    @app.command("import-ilc")
    def import_ilc_cmd(
        floor_dir: Path = typer.Argument(..., help="ILC20 floor directory (site/F1)."),
        bdir: Path = typer.Argument(..., help="Building directory to write."),
        building: str | None = typer.Option(
            None, "--building", help="Building id (default: site dir name)."
        ),
        floor: str | None = typer.Option(
            None, "--floor", help="Floor id (default: floor dir name)."
        ),
        scheduler: str | None = typer.Option(
            None,
            "--scheduler",
            help="sync | threads | processes | distributed (default processes: forked parsers).",
        ),
        workers: int | None = typer.Option(None, "--workers", help="Parser workers (default 2)."),
        address: str | None = AddressOpt,
        checkins: str = typer.Option(
            "start",
            "--checkins",
            help="Waypoints written as check-ins: start (none; the benchmark default) | all "
            "| every:N | end. truth.parquet keeps every waypoint.",
        ),
        chain: bool = typer.Option(
            False,
            "--chain/--no-chain",
            help="Give each walk that the next walk (same floor and phone, within "
            "checkins.chain_gap_s) starts from an end check-in at that start.",
        ),
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """Import an Indoor Location Competition 2.0 floor into a building directory."""
        from pfsurvey.io.checkins import parse_checkin_mode
        from pfsurvey.io.ilc import import_ilc

        ids_or_exit("--building", "building", building)
        ids_or_exit("--floor", "floor", floor)
        setup_logging()
        cfg = config_or_exit(config, sets)
        try:
            mode = parse_checkin_mode(checkins)
        except ValueError as exc:
            fail(exc)
        try:
            rep = import_ilc(
                floor_dir,
                bdir,
                building_id=building,
                floor_id=floor,
                cfg=cfg.ingest,
                workers=workers,
                scheduler=scheduler,
                address=address,
                checkins=mode,
                chain=chain,
                checkins_cfg=cfg.checkins,
            )
        except (PFSurveyError, ValueError) as exc:
            fail(exc)
        typer.echo(
            f"imported {len(rep.imported)} walks, failed {len(rep.failed)}, "
            f"{len(rep.warnings)} warnings, {rep.n_bad_lines} malformed lines skipped, "
            f"{rep.n_checkins} check-ins ({mode})"
            + (f", {len(rep.chains)} walks chained to the next" if chain else "")
            + f" -> {bdir}",
            err=True,
        )
        for w, err in rep.failed:
            typer.echo(f"FAILED {w}: {err}", err=True)
        if rep.failed:
            raise typer.Exit(1)

    @app.command("simulate")
    def simulate_cmd(
        bdir: Path = typer.Argument(..., help="Building directory to write."),
        seed: int = typer.Option(..., "--seed", help="Seed: the same seed writes the same bytes."),
        floors: str | None = typer.Option(
            None,
            "--floors",
            help="Number of floors (default 2); with --on, the floor ids to simulate "
            "(comma-separated; default all of them).",
        ),
        walks_per_floor: int = typer.Option(2, "--walks-per-floor", help="Walks per floor."),
        duration_s: float = typer.Option(600.0, "--duration-s", help="Length of each walk (s)."),
        rate_hz: int = typer.Option(
            100, "--rate-hz", help="Inertial sensor rate (Hz; must divide 1000)."
        ),
        layout: str = typer.Option(
            "office", "--layout", help="Floor layout (pfsurvey.sim.layout.LAYOUTS)."
        ),
        start_heading: str = typer.Option(
            "withheld",
            "--start-heading",
            help="withheld (walk.toml has no start heading, as a real surveyor types "
            "none; the compass must find it) or given (the true one).",
        ),
        on: Path | None = typer.Option(
            None,
            "--on",
            help="Simulate on the floors of this existing building directory (imported from "
            "IMDF, an image or ILC20): room to room through its doors, or along the walkable "
            "skeleton of a floor without rooms.",
        ),
        checkins_every: float | None = typer.Option(
            None,
            "--checkins-every",
            help="A surveyor tap every S seconds into checkins.parquet, off by "
            "sim.tap_sigma_m in place and sim.tap_dt_sd_s in time; declared sigma "
            "checkins.sigma_m. Default: none.",
        ),
        fmt: str = typer.Option(
            "parquet",
            "--format",
            help="parquet (the building directory) or gsd (also each walk as a GetSensorData "
            "log, BDIR/gsd/<walk>.txt, for import-gsd).",
        ),
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """Simulate a building: floorplans, surveyor walks, phone sensors, dense truth."""
        from pfsurvey.sim.build import simulate_building

        cfg = config_or_exit(config, sets)
        on_floors = [f.strip() for f in (floors or "").split(",") if f.strip()] or None
        try:
            n_floors = 2 if on is not None or floors is None else int(floors)
        except ValueError:
            fail(ValueError(f"--floors: expected a number of floors, got {floors!r}"))
        if fmt not in ("parquet", "gsd"):
            fail(ValueError(f"--format: expected parquet or gsd, got {fmt!r}"))
        t0 = time.perf_counter()
        try:
            meta = simulate_building(
                bdir,
                seed,
                floors=n_floors,
                walks_per_floor=walks_per_floor,
                duration_s=duration_s,
                rate_hz=rate_hz,
                layout=layout,
                cfg=cfg.sim,
                start_heading=start_heading,
                on=on,
                on_floors=on_floors,
                checkins_every_s=checkins_every,
                checkin_sigma_m=cfg.checkins.sigma_m,
                gsd=fmt == "gsd",
            )
        except (PFSurveyError, ValueError) as exc:
            fail(exc)
        typer.echo(
            f"simulated building {meta.id}: {len(meta.floors)} floors, {len(meta.walks)} "
            f"walks in {time.perf_counter() - t0:.1f}s -> {bdir}",
            err=True,
        )
