"""Command line: ``pfsurvey run``, one command per stage, and the tools around them.

Every command is a thin wrapper over a library function the tests call directly
(`run_pipeline`, `import_ilc`, `simulate_building`, ...). Exit codes: 0 success, 1 when a
task failed, 2 for bad usage, configuration or input.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import typer

from pfsurvey.cli_artefacts import register_artefact_commands
from pfsurvey.config import ConfigError, load_config
from pfsurvey.errors import PFSurveyError
from pfsurvey.pipeline.registry import load_all_stages

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="PFSurvey: floorplan-anchored path surveys and WiFi fingerprint maps.",
)

log = logging.getLogger("pfsurvey")

ConfigOpt = typer.Option(None, "--config", help="TOML file overriding configs/default.toml.")
SetOpt = typer.Option(None, "--set", help="Override one parameter: section.key=value (repeatable).")
OutOpt = typer.Option(..., "--out", help="Artefact root.")
SchedOpt = typer.Option(None, "--scheduler", help="sync | threads | processes | distributed.")
WorkersOpt = typer.Option(None, "--workers", help="Worker processes/threads.")
AddressOpt = typer.Option(None, "--address", help="tcp://host:port of a running dask scheduler.")
QuietOpt = typer.Option(False, "--quiet", "-q", help="No progress output.")
WalkOpt = typer.Option(None, "--walk", help="Only these walks (repeatable); walk stages only.")
ForceOpt = typer.Option(
    None,
    "--force",
    help="Recompute this stage's tasks even when cached, and everything downstream (repeatable).",
)
DryOpt = typer.Option(
    False, "--dry-run", help="Print what would run and what is cached; write nothing."
)
VerboseOpt = typer.Option(
    False, "--verbose", "-v", help="With --dry-run: every task with its state and cache key."
)


def _version_cb(value: bool) -> None:
    if value:
        from pfsurvey import __version__

        typer.echo(f"pfsurvey {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", callback=_version_cb, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """PFSurvey: floorplan-anchored path surveys and WiFi fingerprint maps."""


def _setup_logging() -> None:
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        # distributed sets its own loggers to INFO; only warnings reach the user
        handler.setLevel(logging.WARNING)
        handler.setFormatter(logging.Formatter("%(levelname)s %(message)s"))
        root.addHandler(handler)
        root.setLevel(logging.WARNING)


def _config(config: list[Path] | None, sets: list[str] | None):
    try:
        return load_config(config or [], sets or [])
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _fail(exc: Exception) -> None:
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(2)


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


def _dry_run(bdirs, out, cfg, stages, walks, force, verbose) -> None:
    """Print per stage how many tasks are cached, to run and skipped, then which run."""
    from pfsurvey.pipeline.dryrun import dry_run, stage_counts

    _setup_logging()
    try:
        recs = dry_run(bdirs, out, cfg, stages=stages, walks=walks, force=force)
    except (PFSurveyError, ValueError, KeyError) as exc:
        _fail(exc)
    per = stage_counts(recs)
    todo = [r for r in recs if r["state"] == "run"]
    typer.echo(f"dry run into {out}: {len(recs)} tasks, {len(todo)} to run (nothing written)")
    typer.echo(f"  {'stage':<14} {'cached':>7} {'to run':>7} {'skipped':>8}")
    for st, c in per.items():
        typer.echo(
            f"  {st:<14} {c['cached']:>7} {c['run']:>7} {c['skipped']:>8}"
            + (f"  failed {c['failed']}" if c["failed"] else "")
        )
    for r in recs if verbose else todo + [r for r in recs if r["state"] == "failed"]:
        where = "/".join(x for x in (r["building"], r.get("floor"), r.get("walk")) if x)
        extra = " (forced)" if r["forced"] else f": {r['error']}" if r.get("error") else ""
        typer.echo(
            f"  {r['state']:<7} {r['stage']} {where}"
            + (f" {r['key']}" if verbose and r["key"] else "")
            + extra
        )


def _run(
    bdirs,
    out,
    cfg,
    scheduler,
    workers,
    address,
    stages,
    walks,
    quiet,
    force=None,
    dry=False,
    verbose=False,
) -> None:
    if dry:
        return _dry_run(bdirs, out, cfg, stages, walks, force, verbose)
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.pipeline.progress import make_progress

    _setup_logging()
    prog = make_progress(quiet=quiet)
    try:
        res = run_pipeline(
            bdirs,
            out,
            cfg,
            scheduler=scheduler,
            workers=workers,
            address=address,
            stages=stages,
            walks=walks,
            progress=prog,
            force=force,
        )
    except (PFSurveyError, ValueError, KeyError) as exc:
        _fail(exc)
    except OSError as exc:  # e.g. the disk filled up mid-run: one line naming the path
        typer.echo(f"error: {_os_error(exc)}", err=True)
        raise typer.Exit(1) from None
    c = res.counts
    typer.echo(
        f"{len(res.records)} tasks in {res.elapsed_s:.1f}s: ok {c.get('ok', 0)}, "
        f"cached {c.get('cached', 0)}, skipped {c.get('skipped', 0)}, "
        f"failed {c.get('failed', 0)}  -> {res.run_json}",
        err=True,
    )
    for r in res.failed:
        if not r.get("upstream_failed"):
            where = "/".join(x for x in (r["building"], r.get("floor"), r.get("walk")) if x)
            typer.echo(f"FAILED {r['stage']} {where}: {r['error']}", err=True)
    if res.failed:
        raise typer.Exit(1)


@app.command("run")
def run_cmd(
    bdirs: list[Path] = typer.Argument(..., help="Building directories."),
    out: Path = OutOpt,
    scheduler: str | None = SchedOpt,
    workers: int | None = WorkersOpt,
    address: str | None = AddressOpt,
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
    walk: list[str] | None = WalkOpt,
    force: list[str] | None = ForceOpt,
    dry_run: bool = DryOpt,
    verbose: bool = VerboseOpt,
    quiet: bool = QuietOpt,
):
    """Run every stage for every walk, floor and building (cached, resumable)."""
    _run(
        bdirs,
        out,
        _config(config, sets),
        scheduler,
        workers,
        address,
        None,
        walk,
        quiet,
        force,
        dry_run,
        verbose,
    )


def _stage_command(name: str, doc: str, has_smoother: bool):
    def cmd(
        bdirs: list[Path] = typer.Argument(..., help="Building directories."),
        out: Path = OutOpt,
        walk: list[str] | None = WalkOpt,
        smoother: str | None = typer.Option(
            None, "--smoother", help="none | pruning | fl | ffbsi | ffbsm (pf1/pf2 only)."
        ),
        scheduler: str | None = typer.Option("sync", "--scheduler"),
        workers: int | None = WorkersOpt,
        address: str | None = AddressOpt,
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
        force: list[str] | None = ForceOpt,
        dry_run: bool = DryOpt,
        verbose: bool = VerboseOpt,
        quiet: bool = QuietOpt,
    ):
        sets = list(sets or [])
        if smoother is not None:
            if not has_smoother:
                _fail(ValueError(f"--smoother does not apply to stage {name}"))
            sets.append(f'{name}.smoother="{smoother}"')
        _run(
            bdirs,
            out,
            _config(config, sets),
            scheduler,
            workers,
            address,
            [name],
            walk,
            quiet,
            force,
            dry_run,
            verbose,
        )

    cmd.__doc__ = f"{doc} [stage {name}, with whatever it needs upstream]"
    return cmd


def _first_line(st) -> str:
    doc = (st.fn.__doc__ or sys.modules[st.fn.__module__].__doc__ or st.name).strip()
    return doc.splitlines()[0].split(": ", 1)[-1]


def _source_command(name: str, variants: dict[str, str], docs: dict[str, str]):
    """One command for the stages that declare ``extra={"command": (name, source)}``:
    ``--source`` picks one of them, or ``both`` (every one)."""
    first = next(iter(variants))
    choices = " | ".join(list(variants) + ["both"])

    def cmd(
        bdirs: list[Path] = typer.Argument(..., help="Building directories."),
        out: Path = OutOpt,
        source: str = typer.Option(
            first,
            "--source",
            help=f"{choices}: " + "; ".join(f"{k}: {d.rstrip('.')}" for k, d in docs.items()) + ".",
        ),
        scheduler: str | None = typer.Option("sync", "--scheduler"),
        workers: int | None = WorkersOpt,
        address: str | None = AddressOpt,
        config: list[Path] | None = ConfigOpt,
        sets: list[str] | None = SetOpt,
        force: list[str] | None = ForceOpt,
        dry_run: bool = DryOpt,
        verbose: bool = VerboseOpt,
        quiet: bool = QuietOpt,
    ):
        stages = (
            list(variants.values())
            if source == "both"
            else ([variants[source]] if source in variants else None)
        )
        if stages is None:
            _fail(ValueError(f"--source must be {', '.join(variants)} or both, not {source!r}"))
        _run(
            bdirs,
            out,
            _config(config, sets),
            scheduler,
            workers,
            address,
            stages,
            None,
            quiet,
            force,
            dry_run,
            verbose,
        )

    cmd.__doc__ = f"{docs[first].rstrip('.')} (and whatever it needs upstream); see --source."
    return cmd


def _register_stage_commands() -> None:
    import dataclasses

    from pfsurvey.config import Config

    groups: dict[str, dict[str, str]] = {}
    docs: dict[str, dict[str, str]] = {}
    for name, st in load_all_stages().items():
        doc = _first_line(st)
        if st.extra.get("command"):  # one command with --source
            cmd_name, source = st.extra["command"]
            groups.setdefault(cmd_name, {})[source] = name
            docs.setdefault(cmd_name, {})[source] = doc
            continue
        fields: set[str] = set()  # the stage's config section's fields
        if st.config:
            fields = {f.name for f in dataclasses.fields(type(Config().section(st.config)))}
        has_smoother = "smoother" in fields
        app.command(name.replace("_", "-"))(_stage_command(name, doc, has_smoother))
    for cmd_name, variants in groups.items():
        app.command(cmd_name.replace("_", "-"))(_source_command(cmd_name, variants, docs[cmd_name]))


_register_stage_commands()


@app.command("config")
def config_cmd(config: list[Path] | None = ConfigOpt, sets: list[str] | None = SetOpt):
    """Print the effective config (defaults, then --config files, then --set) as TOML."""
    from pfsurvey.config_toml import config_to_toml

    cfg = _config(config, sets)
    sources = [str(p) for p in config or []] + [f"--set {s}" for s in sets or []]
    typer.echo(
        config_to_toml(
            cfg,
            header="pfsurvey effective config: the defaults"
            + "".join(f", then {s}" for s in sources)
            + "\nload it back with: pfsurvey run ... --config FILE",
        ),
        nl=False,
    )


@app.command("locate")
def locate_cmd(
    art: Path = typer.Argument(..., help="Artefact root holding the maps."),
    bdir: Path = typer.Argument(..., help="Building directory of the walk."),
    walk: str = typer.Option(..., "--walk", help="Walk whose WiFi scans to position."),
    floor: str | None = typer.Option(None, "--floor", help="Map floor (default: the walk's)."),
    out_file: Path | None = typer.Option(None, "--out", help="Write a Parquet table."),
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
):
    """One-shot positioning of a walk's WiFi scans on a floor's map: t_ms, x_m, y_m."""
    from pfsurvey.maps.locate import locate_walk

    cfg = _config(config, sets)
    try:
        df = locate_walk(art, bdir, walk, floor, cfg)
    except PFSurveyError as exc:
        _fail(exc)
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
    art: Path = typer.Argument(..., help="Artefact root holding the fingerprint database."),
    bdir: Path = typer.Argument(..., help="Building directory of the walk."),
    walk: str = typer.Option(..., "--walk"),
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
):
    """Which floor each WiFi scan of a walk was taken on (against the building's maps)."""
    from pfsurvey.io.building import read_building, read_wifi, validate_id, walk_dir
    from pfsurvey.maps.fingerprints import read_database
    from pfsurvey.maps.floorclass import classify_floors, maps_from_database

    cfg = _config(config, sets)
    try:
        validate_id(walk, "walk", bdir)
        meta = read_building(bdir)
        maps = maps_from_database(read_database(art)["maps"], meta.id)
        wifi = read_wifi(walk_dir(bdir, walk) / "wifi.parquet")
    except (PFSurveyError, FileNotFoundError, KeyError) as exc:
        _fail(exc)
    res = classify_floors(
        maps, wifi, cfg.gpmap.unheard_dbm, cfg.locate.unheard_std_db, cfg.survey_points.max_age_ms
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
    floor: str | None = typer.Option(None, "--floor", help="Floor id (default: floor dir name)."),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="sync | threads | processes | distributed (default processes: forked parsers).",
    ),
    workers: int | None = typer.Option(None, "--workers", help="Parser workers (default 2)."),
    address: str | None = AddressOpt,
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
):
    """Import an Indoor Location Competition 2.0 floor into a building directory."""
    from pfsurvey.io.ilc import import_ilc

    _setup_logging()
    cfg = _config(config, sets)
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
        )
    except (PFSurveyError, ValueError) as exc:
        _fail(exc)
    typer.echo(
        f"imported {len(rep.imported)} walks, failed {len(rep.failed)}, "
        f"{len(rep.warnings)} warnings, {rep.n_bad_lines} malformed lines skipped "
        f"-> {bdir}",
        err=True,
    )
    for w, err in rep.failed:
        typer.echo(f"FAILED {w}: {err}", err=True)
    if rep.failed:
        raise typer.Exit(1)


@app.command("simulate")
def simulate_cmd(
    bdir: Path = typer.Argument(..., help="Building directory to write."),
    seed: int = typer.Option(..., "--seed"),
    floors: int = typer.Option(2, "--floors"),
    walks_per_floor: int = typer.Option(2, "--walks-per-floor"),
    duration_s: float = typer.Option(600.0, "--duration-s"),
    rate_hz: int = typer.Option(100, "--rate-hz"),
    layout: str = typer.Option("office", "--layout"),
    start_heading: str = typer.Option(
        "withheld",
        "--start-heading",
        help="withheld (walk.toml has no start heading, as a real surveyor types "
        "none; the compass must find it) or given (the true one).",
    ),
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
):
    """Simulate a building: floorplans, surveyor walks, phone sensors, dense truth."""
    from pfsurvey.sim.build import simulate_building

    cfg = _config(config, sets)
    t0 = time.perf_counter()
    try:
        meta = simulate_building(
            bdir,
            seed,
            floors=floors,
            walks_per_floor=walks_per_floor,
            duration_s=duration_s,
            rate_hz=rate_hz,
            layout=layout,
            cfg=cfg.sim,
            start_heading=start_heading,
        )
    except (PFSurveyError, ValueError) as exc:
        _fail(exc)
    typer.echo(
        f"simulated building {meta.id}: {len(meta.floors)} floors, {len(meta.walks)} "
        f"walks in {time.perf_counter() - t0:.1f}s -> {bdir}",
        err=True,
    )


@app.command("nightly")
def nightly_cmd(
    manifest: Path = typer.Argument(..., help="Nightly manifest (TOML)."),
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
    quiet: bool = QuietOpt,
):
    """Absorb each building's inbox of new walks, rerun what changed, publish the database."""
    from pfsurvey.nightly import run_nightly
    from pfsurvey.pipeline.progress import make_progress

    _setup_logging()
    cfg = _config(config, sets)
    try:
        doc = run_nightly(manifest, cfg, progress=make_progress(quiet=quiet))
    except (PFSurveyError, ValueError) as exc:
        _fail(exc)
    for b in doc["inbox"]:
        typer.echo(
            f"inbox {b.get('building')}: added {len(b.get('added', []))}, replaced "
            f"{len(b.get('replaced', []))}, rejected {len(b.get('rejected', []))}"
            + (f" ({b['error']})" if b.get("error") else ""),
            err=True,
        )
        for w, why in b.get("rejected", []):
            typer.echo(f"  REJECTED {w}: {why}", err=True)
    typer.echo(f"tasks: {doc['counts']} in {doc['elapsed_s']} s", err=True)
    for f in doc["failed"]:
        typer.echo(
            f"FAILED {f['stage']} {f['building']}/{f.get('walk') or f.get('floor') or ''}: "
            f"{f['error']}",
            err=True,
        )
    if doc["failed"]:
        raise typer.Exit(1)


@app.command("demo")
def demo_cmd(
    workdir: Path = typer.Option(
        Path("pfsurvey-demo"), "--dir", help="Where to write the demo building and artefacts."
    ),
    seed: int = typer.Option(7, "--seed"),
    scheduler: str | None = SchedOpt,
    workers: int | None = WorkersOpt,
):
    """Simulate a small building and run every stage on it (no arguments, no network)."""
    from pfsurvey.sim.build import simulate_building

    cfg = load_config()
    bdir, art = workdir / "building", workdir / "art"
    typer.echo(f"simulating a small building into {bdir} ...", err=True)
    simulate_building(
        bdir,
        seed,
        floors=2,
        walks_per_floor=1,
        duration_s=180.0,
        rate_hz=100,
        layout="small",
        cfg=cfg.sim,
    )
    _run([bdir], art, cfg, scheduler, workers, None, None, None, False)
    typer.echo(
        f"demo done: trajectories under {art / 'trajectories'}, run log {art / 'run.json'}",
        err=True,
    )


register_artefact_commands(app)


def main() -> None:  # pragma: no cover - console entry
    app()
