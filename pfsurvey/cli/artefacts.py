"""The commands that read an artefact root: ``status``, ``evaluate``, ``report``, ``show``, ``gc``.

Each reads the root through its index; `register_artefact_commands` adds them to the CLI.

Each reads the root through `pfsurvey.pipeline.view.RunView`, so it covers every building
ever run into the root; an artefact root without a run is refused with exit 2.
"""

from __future__ import annotations

from pathlib import Path

import typer

from pfsurvey.cli.common import QuietOpt, fail, ids_or_exit
from pfsurvey.config import ConfigError
from pfsurvey.errors import PFSurveyError
from pfsurvey.files import json_text

__all__ = ["quality_lines", "register_artefact_commands"]


def quality_lines(recs: list[dict]) -> list[str]:
    """``status``'s walk-quality lines: the counts, then each walk not ``ok`` by name.

    Parameters
    ----------
    recs : list of dict
        `pfsurvey.pipeline.status.artefact_status` records; those with ``quality`` count.

    Returns
    -------
    list of str
        ``walk quality: ok N, ambiguous N, lost N; heading source: ...`` and one
        ``  AMBIGUOUS|LOST building/floor/walk: reasons`` line per such walk (none if no
        record has a verdict).
    """
    verdicts = [t for t in recs if t.get("quality")]
    if not verdicts:
        return []
    count = {q: sum(t["quality"] == q for t in verdicts) for q in ("ok", "ambiguous", "lost")}
    heads: dict[str, int] = {}
    for t in recs:
        if t.get("heading_source"):
            heads[t["heading_source"]] = heads.get(t["heading_source"], 0) + 1
    out = [
        "walk quality: "
        + ", ".join(f"{k} {v}" for k, v in count.items())
        + "; heading source: "
        + ", ".join(f"{k} {v}" for k, v in sorted(heads.items()))
    ]
    for q in ("lost", "ambiguous"):
        out += [
            f"  {q.upper()} {t['building']}/{t['floor']}/{t['walk']}: "
            + "; ".join(t.get("quality_reasons") or [])
            for t in verdicts
            if t["quality"] == q
        ]
    return out


def register_artefact_commands(app: typer.Typer) -> None:
    """Add the artefact-root commands to ``app``."""

    def _view(out: Path):
        """The artefact root's `RunView`, or exit 2 naming what is missing or unreadable."""
        from pfsurvey.pipeline.view import RunView

        try:
            return RunView(out)
        except PFSurveyError as exc:
            fail(exc)

    def _checkins(view) -> dict[str, list[dict]]:
        """Each building's check-in counts (`pfsurvey.io.chains.checkin_summary`); a building
        directory that cannot be read is left out (status reports its tasks anyway)."""
        from pfsurvey.io.chains import checkin_summary

        out = {}
        for b in view.buildings:
            bdir = view.bdir(b)
            if not bdir:
                continue
            try:
                rows = checkin_summary(bdir)
            except (PFSurveyError, OSError):
                continue
            if rows:
                out[b] = rows
        return out

    @app.command("status")
    def status_cmd(
        out: Path = typer.Argument(..., help="Artefact root.", metavar="ART"),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ):
        """What is cached, skipped, failed or missing, for every building run into ART (each
        with the config and selection of its latest run)."""
        from pfsurvey.pipeline.status import artefact_status

        view = _view(out)
        try:
            recs = artefact_status(out, view)
        except (PFSurveyError, ConfigError) as exc:
            fail(exc)
        per: dict[str, dict[str, int]] = {}
        for t in recs:
            per.setdefault(t["stage"], {}).setdefault(t["state"], 0)
            per[t["stage"]][t["state"]] += 1
        checkins = _checkins(view)
        if as_json:
            typer.echo(json_text({"stages": per, "tasks": recs, "checkins": checkins}, indent=1))
            return
        for b in view.buildings:
            e = view.entry(b)
            typer.echo(f"building {b}: latest run finished {e.get('finished')}")
            floors: dict[str, list[int]] = {}
            for c in checkins.get(b, []):
                n = floors.setdefault(c["floor"], [0, 0, 0])
                n[0] += 1
                n[1] += c["n_tap"]
                n[2] += c["n_chain"]
            for fl, (nw, nt, nc) in floors.items():
                typer.echo(
                    f"  check-ins on {fl}: {nt} taps and {nc} from chained walks, on {nw} walks"
                )
        typer.echo("now:")
        for st, c in per.items():
            typer.echo(f"  {st:<14} " + "  ".join(f"{k} {v}" for k, v in sorted(c.items())))
        for t in recs:
            if t["state"] == "failed" and not t.get("upstream_failed"):
                where = "/".join(x for x in (t["building"], t.get("floor"), t.get("walk")) if x)
                typer.echo(f"  FAILED {t['stage']} {where}: {t['error']}")
        for line in quality_lines(recs):
            typer.echo(line)

    @app.command("evaluate")
    def evaluate_cmd(
        out: Path = typer.Argument(..., help="Artefact root.", metavar="ART"),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ):
        """Error percentiles, room accuracy and loop closures of every method against truth,
        for every building run into ART."""
        from pfsurvey.trajectory_accuracy import evaluate_tasks, floor_lines, text_cell

        view = _view(out)
        res = evaluate_tasks(out, list(view.records()), view=view)
        if as_json:
            typer.echo(json_text(res, indent=1, default=str))
            return
        typer.echo(
            f"{'walk':<28} {'method':<12} {'truth':<9} {'n':>5} {'p50 m':>7} {'p90 m':>7} "
            f"{'room':>6} {'±1.5s':>6} {'heading':<8} {'quality':<9}"
        )
        several = len({e["building"] for e in res["walks"]}) > 1
        for e in res["walks"]:
            name = f"{e['building']}/{e['walk']}"[-28:] if several else e["walk"][:28]
            room = text_cell(e["room_accuracy"], ".3f")
            tol = text_cell(e.get("room_accuracy_door_tol"), ".3f")
            p50 = text_cell(e["error_p50_m"], ".2f")
            p90 = text_cell(e["error_p90_m"], ".2f")
            typer.echo(
                f"{name:<28} {e['method']:<12} {e['truth']:<9} {e['n']:>5} "
                f"{p50:>7} {p90:>7} {room:>6} {tol:>6} {e.get('heading_source') or '-':<8} "
                f"{e.get('quality') or '-':<9}"
            )
        for fl in res["floors"]:
            typer.echo("\n".join(floor_lines(fl)))

    @app.command("report")
    def report_cmd(
        out: Path = typer.Argument(..., help="Artefact root.", metavar="ART"),
        workers: int | None = typer.Option(None, "--workers", help="Figure processes (default 2)."),
        redraw: bool = typer.Option(
            False, "--redraw", help="Draw every figure (default: reuse unchanged ones)."
        ),
        quiet: bool = QuietOpt,
    ):
        """Write the HTML report (index, floor and walk pages, PNG figures) under ART/report/,
        for every building run into ART."""
        from pfsurvey.report import write_report

        _view(out)
        try:
            pages = write_report(
                out,
                workers=workers,
                reuse=not redraw,
                progress=None if quiet else (lambda s: typer.echo(s, err=True)),
            )
        except PFSurveyError as exc:  # a read-only root, a gc holding it: before any work
            fail(exc)
        except OSError as exc:  # e.g. the disk filled up mid-report: one line naming the path
            where = f"{exc.filename}: " if exc.filename else ""
            typer.echo(f"error: {where}{exc.strerror or exc}", err=True)
            raise typer.Exit(1) from None
        typer.echo(str(pages[0]))

    def _echo_rows(rows: list[dict], cols: list[str]) -> None:
        if not rows:
            return
        width = {
            c: max(len(c), *(len(str(r.get(c) if r.get(c) is not None else "-")) for r in rows))
            for c in cols[:-1]
        }
        typer.echo("  ".join(f"{c:<{width[c]}}" for c in cols[:-1]) + f"  {cols[-1]}")
        for r in rows:
            typer.echo(
                "  ".join(
                    f"{str(r.get(c) if r.get(c) is not None else '-'):<{width[c]}}"
                    for c in cols[:-1]
                )
                + f"  {r.get(cols[-1])}"
            )

    @app.command("show")
    def show_cmd(
        out: Path = typer.Argument(..., help="Artefact root.", metavar="ART"),
        building: str | None = typer.Option(None, "--building", help="Only this building's."),
        floor: str | None = typer.Option(None, "--floor", help="Only this floor's."),
        walk: str | None = typer.Option(None, "--walk", help="Only this walk's."),
        stage: str | None = typer.Option(
            None, "--stage", help="Only this stage's artefacts (no published files)."
        ),
        table: str | None = typer.Option(
            None,
            "--table",
            help="Print the head of this table of the one artefact selected (needs --stage).",
        ),
        rows: int = typer.Option(10, "--rows", help="Rows of --table to print."),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ):
        """List ART's current artefacts (stage, status, tables, cache path) and published
        files, or print the head of one table."""
        from pfsurvey.pipeline.show import artefact_rows, product_rows, table_head

        for option, what, value in (
            ("--building", "building", building),
            ("--floor", "floor", floor),
            ("--walk", "walk", walk),
            ("--stage", "stage", stage),
            ("--table", "table", table),
        ):
            ids_or_exit(option, what, value)
        view = _view(out)
        if table is not None and stage is None:
            fail(ValueError("--table needs --stage (the stage whose artefact holds the table)"))
        try:
            if table is not None and stage is not None:
                df = table_head(view, stage, table, building, floor, walk, rows)
                typer.echo(df.to_json(orient="records") if as_json else df.to_string(index=False))
                return
            arts = artefact_rows(view, building, floor, walk, stage)
            prods = [] if stage else product_rows(view, building, floor, walk)
        except KeyError as exc:
            fail(ValueError(exc.args[0] if exc.args else str(exc)))
        if as_json:
            typer.echo(json_text({"artefacts": arts, "published": prods}, indent=1))
            return
        for r in arts:
            r["tables"] = ",".join(r["tables"]) or "-"
        _echo_rows(arts, ["building", "floor", "walk", "stage", "status", "tables", "path"])
        if prods:
            typer.echo("published:")
            _echo_rows(prods, ["product", "building", "floor", "walk", "path"])

    @app.command("gc")
    def gc_cmd(
        out: Path = typer.Argument(..., help="Artefact root.", metavar="ART"),
        dry_run: bool = typer.Option(False, "--dry-run", help="List, remove nothing."),
    ):
        """Drop the cache entries no current index references (what earlier configs, inputs
        and versions left behind), the published files of walks no longer in the index and
        the temp folders of killed runs and reports. Refused (exit 2) while a run or report
        uses ART, or when an index file is unreadable."""
        from pfsurvey.pipeline.gc import collect_garbage

        try:
            res = collect_garbage(out, dry_run=dry_run)
        except PFSurveyError as exc:
            fail(exc)
        for d in res.removed + res.unpublished + res.temps:
            typer.echo(str(d))
        for link in sorted(set(res.links)):
            typer.echo(f"note: {link} is a symbolic link: not followed, left alone", err=True)
        verb = "would drop" if dry_run else "dropped"
        typer.echo(
            f"{verb} {len(res.removed)} cache entries ({res.freed_bytes / 1e6:.1f} MB), "
            f"kept {res.kept}; {len(res.unpublished)} published files of walks no longer "
            f"indexed, {len(res.temps)} temp folders",
            err=True,
        )
