"""The CLI's floorplan commands ``import-floorplan`` and ``floorplan``.

`register_floorplan_commands` adds them to the CLI."""

from __future__ import annotations

from pathlib import Path

import typer

from pfsurvey.cli.common import ConfigOpt, SetOpt, config_or_exit, fail, setup_logging
from pfsurvey.errors import PFSurveyError

__all__ = ["register_floorplan_commands"]


def _existing_georef(bdir: Path, floor: str | None, src: Path):
    """The georeference ``bdir``'s building.toml holds for the floor an image import writes
    (``floor``, else the image's name), or None."""
    import re

    from pfsurvey.io.building import read_building

    if not (bdir / "building.toml").exists():
        return None
    fid = floor or (re.sub(r"[^A-Za-z0-9_.-]+", "_", src.stem).strip("_.") or "F1")
    return dict(read_building(bdir).georef).get(fid)


def register_floorplan_commands(app: typer.Typer) -> None:
    """Add ``import-floorplan`` and ``floorplan`` to ``app``."""

    @app.command("import-floorplan")
    def import_floorplan_cmd(
        src: Path = typer.Argument(
            ..., help="IMDF folder or .zip, floorplan GeoJSON (metres), or image."
        ),
        bdir: Path = typer.Argument(..., help="Building directory to write or update."),
        fmt: str = typer.Option(..., "--format", help="imdf | geojson | image."),
        floor: str | None = typer.Option(
            None,
            "--floor",
            help="imdf: import only this level (floor id or level id); "
            "geojson/image: the floor id to write.",
        ),
        building: str | None = typer.Option(
            None,
            "--building",
            help="Building id (default: the existing one, else the IMDF venue name, else "
            "the directory name).",
        ),
        georef: str | None = typer.Option(
            None,
            "--georef",
            help="LAT,LON[,ROT_DEG]: the floor frame's origin on WGS-84 and its +x axis "
            "(deg counter-clockwise from east); geojson/image only.",
        ),
        scale_m_per_px: float | None = typer.Option(
            None, "--scale-m-per-px", help="image: metres per pixel (> 0)."
        ),
        origin_px: str | None = typer.Option(
            None,
            "--origin-px",
            help="image, with --scale-m-per-px: PX,PY, the pixel of floor (0, 0) "
            "(default the bottom-left corner).",
        ),
        rotation_deg: float | None = typer.Option(
            None,
            "--rotation-deg",
            help="image, with --scale-m-per-px: the image's +x axis, deg counter-clockwise "
            "from floor +x (default 0).",
        ),
        control_points: str | None = typer.Option(
            None,
            "--control-points",
            help='image: "px,py,x,y;px,py,x,y[;...]", pixels to floor metres (a '
            "least-squares similarity of the flipped image; two points suffice).",
        ),
        cal: str | None = typer.Option(
            None,
            "--cal",
            help='image: "lat,lon,rotation_deg,m_per_px" (IPIN style): the image centre on '
            "WGS-84, the image's up bearing (deg clockwise from north), the scale.",
        ),
        walkable_color: str | None = typer.Option(
            None,
            "--walkable-color",
            help="image: walkable pixels' colour (#rrggbb or r,g,b; default Otsu's threshold).",
        ),
        wall_color: str | None = typer.Option(
            None, "--wall-color", help="image: walls' colour (#rrggbb or r,g,b)."
        ),
        color_tol: float | None = typer.Option(
            None,
            "--color-tol",
            help="image: RGB distance a pixel may be from the colour (default "
            "floorplan_image.color_tol).",
        ),
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
    ):
        """Write or update a building's floors, floorplans and georeferences from an IMDF
        archive, a floorplan GeoJSON or an image; the building's walks are kept."""
        from pfsurvey.io.floorplan_import import import_floorplan
        from pfsurvey.io.georef import parse_georef

        setup_logging()
        cfg = config_or_exit(config, sets)
        # a format's own options (the image calibration) are declared above and collected
        # here, then go to its reader as keyword arguments (import_floorplan's
        # **format_options); None means "not given" and is not passed
        format_options: dict[str, object] = {
            "scale_m_per_px": scale_m_per_px,
            "origin_px": origin_px,
            "rotation_deg": rotation_deg,
            "control_points": control_points,
            "cal": cal,
            "walkable_color": walkable_color,
            "wall_color": wall_color,
            "color_tol": color_tol,
        }
        try:
            geo = parse_georef(georef) if georef is not None else None
            if cal is not None:
                # --cal goes through the floor's georeference: --georef, else the one the
                # building already has for the floor
                format_options["cal_georef"] = geo or _existing_georef(bdir, floor, src)
            rep = import_floorplan(
                src,
                bdir,
                fmt,
                floor=floor,
                cfg=cfg,
                building=building,
                georef=geo,
                **{k: v for k, v in format_options.items() if v is not None},
            )
        except (PFSurveyError, ValueError) as exc:
            fail(exc)
        for line in rep.lines():
            typer.echo(line)

    @app.command("floorplan")
    def floorplan_cmd(
        bdir: Path = typer.Argument(..., help="Building directory."),
        floor: str = typer.Option(..., "--floor", help="Floor id."),
        out: Path | None = typer.Option(
            None, "--out", help="PNG to write (default: ./floorplan_<BDIR name>_<F>.png)."
        ),
    ):
        """Draw what pfsurvey will use of a floor: walkable area, walls, doors, rooms, the
        source image underneath, a scale bar and a north arrow."""
        from pfsurvey.floorplan.draw import render_floor

        try:
            path = render_floor(bdir, floor, out)
        except PFSurveyError as exc:
            fail(exc)
        typer.echo(str(path))
