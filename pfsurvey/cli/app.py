"""Command line: ``pfsurvey run``, one command per stage, and the tools around them.

Every command is a thin wrapper over a library function the tests call directly
(`run_pipeline`, `import_ilc`, `simulate_building`, ...). Exit codes: 0 success, 1 when a
task failed, 2 for bad usage, configuration or input.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import typer

from pfsurvey.cli.artefacts import register_artefact_commands
from pfsurvey.cli.common import (
    AddressOpt,
    ConfigOpt,
    DryOpt,
    ForceOpt,
    OutOpt,
    QuietOpt,
    SchedOpt,
    SetOpt,
    StageSchedOpt,
    VerboseOpt,
    WalkOpt,
    WorkersOpt,
    config_or_exit,
    fail,
    ids_or_exit,
    setup_logging,
)
from pfsurvey.cli.floorplan import register_floorplan_commands
from pfsurvey.cli.gsd import register_gsd_commands
from pfsurvey.cli.help import App
from pfsurvey.cli.tools import register_tool_commands
from pfsurvey.config import load_config
from pfsurvey.errors import PFSurveyError
from pfsurvey.pipeline.registry import load_all_stages

app = App(
    add_completion=False,
    no_args_is_help=True,
    help="PFSurvey: floorplan-anchored path surveys and WiFi fingerprint maps.",
)

log = logging.getLogger("pfsurvey")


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


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


def _dry_run(bdirs, out, cfg, stages, walks, force, verbose) -> None:
    """Print per stage how many tasks are cached, to run and skipped, then which run."""
    from pfsurvey.pipeline.dryrun import dry_run, stage_counts

    setup_logging()
    try:
        recs = dry_run(bdirs, out, cfg, stages=stages, walks=walks, force=force)
    except (PFSurveyError, ValueError, KeyError) as exc:
        fail(exc)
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


def _say_if_compiling() -> None:
    """Say so before a run whose filter tasks compile numba's kernels (up to a minute, once)."""
    from pfsurvey.pipeline.warm import kernels_cold

    if kernels_cold():
        typer.echo(
            "compiling the filter kernels with numba (first run only, up to a minute on 2 "
            f"cores; later runs load them from {os.environ.get('NUMBA_CACHE_DIR')}) ...",
            err=True,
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
    ids_or_exit("--walk", "walk", walks)
    ids_or_exit("--force", "stage", force)
    if dry:
        return _dry_run(bdirs, out, cfg, stages, walks, force, verbose)
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.pipeline.progress import make_progress

    setup_logging()
    prog = make_progress(quiet=quiet)
    if not quiet and not address:
        _say_if_compiling()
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
        fail(exc)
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
    bdirs: list[Path] = typer.Argument(..., help="Building directories.", metavar="BDIR"),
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
        config_or_exit(config, sets),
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
        bdirs: list[Path] = typer.Argument(..., help="Building directories.", metavar="BDIR"),
        out: Path = OutOpt,
        walk: list[str] | None = WalkOpt,
        smoother: str | None = typer.Option(
            None, "--smoother", help="none | pruning | fl | ffbsi | ffbsm (pf1/pf2 only)."
        ),
        scheduler: str | None = StageSchedOpt,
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
                fail(ValueError(f"--smoother does not apply to stage {name}"))
            sets.append(f'{name}.smoother="{smoother}"')
        _run(
            bdirs,
            out,
            config_or_exit(config, sets),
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
    """The first paragraph of the stage function's (or module's) docstring, on one line."""
    doc = (st.fn.__doc__ or sys.modules[st.fn.__module__].__doc__ or st.name).strip()
    para = " ".join(doc.split("\n\n", 1)[0].split())
    return para.split(": ", 1)[-1]


def _lower(text: str) -> str:
    """``The floor's map`` -> ``the floor's map``; ``PF1 ...`` and ``RSS90 ...`` stay."""
    return text[:1].lower() + text[1:] if text[1:2].islower() else text


def _source_command(name: str, variants: dict[str, str], docs: dict[str, str]):
    """One command for the stages that declare ``extra={"command": (name, source)}``:
    ``--source`` picks one of them, or ``both`` (every one)."""
    first = next(iter(variants))
    choices = " | ".join(list(variants) + ["both"])

    def cmd(
        bdirs: list[Path] = typer.Argument(..., help="Building directories.", metavar="BDIR"),
        out: Path = OutOpt,
        source: str = typer.Option(
            first,
            "--source",
            help=f"{choices}: "
            + "; ".join(f"{k}: {_lower(d).rstrip('.')}" for k, d in docs.items())
            + ".",
        ),
        scheduler: str | None = StageSchedOpt,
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
            fail(ValueError(f"--source must be {', '.join(variants)} or both, not {source!r}"))
        _run(
            bdirs,
            out,
            config_or_exit(config, sets),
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

    cmd.__doc__ = f"{docs[first].rstrip('.')}, and whatever it needs upstream; see --source."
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
def config_cmd(
    config: list[Path] | None = ConfigOpt,
    sets: list[str] | None = SetOpt,
    explain: str | None = typer.Option(
        None,
        "--explain",
        metavar="SECTION[.KEY]",
        help="Print one key's default, unit, rule, doc and provenance note instead (a bare SECTION: its keys).",
    ),
):
    """Print the effective config (defaults, then --config files, then --set) as TOML."""
    from pfsurvey.config import ConfigError
    from pfsurvey.config.toml_text import config_to_toml

    if explain is not None:
        from pfsurvey.config.explain import explain as explain_key

        try:
            typer.echo(explain_key(explain), nl=False)
        except ConfigError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        return
    cfg = config_or_exit(config, sets)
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

    setup_logging()
    cfg = config_or_exit(config, sets)
    try:
        doc = run_nightly(manifest, cfg, progress=make_progress(quiet=quiet))
    except (PFSurveyError, ValueError) as exc:
        fail(exc)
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
    seed: int = typer.Option(7, "--seed", help="Seed of the simulated building."),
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
        f"demo done: trajectories under {art / 'trajectories'}, run log {art / 'run.json'}.\n"
        f"Next: pfsurvey report {art}  (writes {art / 'report'}; open "
        f"{art / 'report' / 'index.html'} in a browser)",
        err=True,
    )


register_tool_commands(app)
register_gsd_commands(app)
register_artefact_commands(app)
register_floorplan_commands(app)


def main() -> None:  # pragma: no cover - console entry
    app()
