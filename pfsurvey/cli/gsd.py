"""The ``import-gsd`` command: GetSensorData logs into a building directory.

`register_gsd_commands` adds it to the CLI; recording such logs: docs/recording.md."""

from __future__ import annotations

from pathlib import Path

import typer

from pfsurvey.cli.common import AddressOpt, ConfigOpt, SetOpt, config_or_exit, fail, setup_logging
from pfsurvey.errors import PFSurveyError

__all__ = ["register_gsd_commands"]


def register_gsd_commands(app: typer.Typer) -> None:
    """Add ``import-gsd`` to ``app``."""

    @app.command("import-gsd")
    def import_gsd_cmd(
        paths: list[Path] = typer.Argument(
            ...,
            help="GetSensorData .txt logs, then the building directory (docs/recording.md).",
            metavar="LOG... BDIR",
        ),
        floor: str | None = typer.Option(
            None, "--floor", help="Floor id of every tap (single-floor logs)."
        ),
        floor_map: str | None = typer.Option(
            None,
            "--floor-map",
            help="POSI floor value -> floor id, e.g. '0=F0,-2=Fm2' (logs that change floor "
            "are split, one walk per floor).",
        ),
        floorplan: Path | None = typer.Option(
            None, "--floorplan", help="GeoJSON floorplan (floor metres) of the new floor."
        ),
        no_floorplan: bool = typer.Option(
            False, "--no-floorplan", help="New floors get no walls: the taps' bounding box."
        ),
        georef: str | None = typer.Option(
            None,
            "--georef",
            help="LAT,LON,ROT_DEG: the floor frame's origin and its x axis counter-clockwise "
            "from east (POSI lat/lon -> floor metres).",
        ),
        tap_coords: Path | None = typer.Option(
            None, "--tap-coords", help="CSV counter,x_m,y_m for POSI lines carrying 0, 0."
        ),
        checkins: str = typer.Option(
            "all", "--checkins", help="Which taps become check-ins: start | all | every:N | end."
        ),
        building: str | None = typer.Option(
            None,
            "--building",
            help="Building id (default: the directory's, else the logs' POSI building).",
        ),
        posi_building: str | None = typer.Option(
            None,
            "--posi-building",
            help="The POSI building field the logs must carry (default: the building id).",
        ),
        chain: bool = typer.Option(
            True,
            "--chain/--no-chain",
            help="A walk that the same phone's next log continues on the same floor within "
            "checkins.chain_gap_s gets an end check-in at that log's start (default on).",
        ),
        scheduler: str | None = typer.Option(
            None, "--scheduler", help="sync | threads | processes | distributed (parsing)."
        ),
        workers: int | None = typer.Option(None, "--workers", help="Parser workers (default 2)."),
        address: str | None = AddressOpt,
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """Import GetSensorData (v2.x) logs: one walk per log (per floor), taps as truth and
        check-ins. Exit 2 when a log was refused as bad input (the others are imported)."""
        from pfsurvey.io.checkins import parse_checkin_mode
        from pfsurvey.io.georef import parse_georef
        from pfsurvey.io.gsd_import import GsdOptions, import_gsd, parse_floor_map

        setup_logging()
        cfg = config_or_exit(config, sets)
        if len(paths) < 2:
            fail(ValueError("give at least one LOG and then the building directory BDIR"))
        *logs, bdir = paths
        try:
            opts = GsdOptions(
                floor=floor,
                floor_map=parse_floor_map(floor_map) if floor_map else (),
                floorplan=floorplan,
                no_floorplan=no_floorplan,
                georef=parse_georef(georef) if georef else None,
                tap_coords=tap_coords,
                checkins=parse_checkin_mode(checkins),
                chain=chain,
                building=building,
                posi_building=posi_building,
            )
            rep = import_gsd(
                logs,
                bdir,
                opts,
                cfg=cfg.ingest,
                checkins_cfg=cfg.checkins,
                scheduler=scheduler,
                workers=workers,
                address=address,
            )
        except (PFSurveyError, ValueError) as exc:
            fail(exc)
        for name, off, mad, p99 in rep.clocks:
            typer.echo(
                f"{name}: app -> sensor clock offset {off / 1000:.4f} s "
                f"(residual MAD {mad:.1f} ms, p99 {p99:.1f} ms)",
                err=True,
            )
        skipped = ", ".join(f"{k} {v}" for k, v in sorted(rep.n_skipped.items()))
        typer.echo(
            f"imported {len(rep.imported)} walks on floor(s) {', '.join(rep.floors) or '-'} of "
            f"building {rep.building}, failed {len(rep.failed)} log(s), {len(rep.warnings)} "
            f"warnings, skipped records: {skipped or 'none'}, {len(rep.chains)} walks chained "
            f"to the next; {rep.elapsed_s:.2f} s -> {bdir}",
            err=True,
        )
        for name, err in rep.failed:
            typer.echo(f"FAILED {name}: {err}", err=True)
        if rep.failed:
            raise typer.Exit(2)
