"""What the CLI's command modules share: the typer options and the exits on bad usage."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable
from pathlib import Path

import typer

from pfsurvey.config import ConfigError, RunConfig, load_config

__all__ = ["bdir_and_art", "config_or_exit", "fail", "ids_or_exit", "setup_logging"]

ConfigOpt = typer.Option(None, "--config", help="TOML file overriding configs/default.toml.")
SetOpt = typer.Option(None, "--set", help="Override one parameter: section.key=value (repeatable).")
OutOpt = typer.Option(..., "--out", help="Artefact root.")
_SCHEDULERS = "sync | threads | processes | distributed"
SchedOpt = typer.Option(
    None,
    "--scheduler",
    help=f"{_SCHEDULERS}.",
    show_default=f"config run.scheduler = {RunConfig().scheduler}",
)
#: a stage command runs in-process unless told otherwise
StageSchedOpt = typer.Option("sync", "--scheduler", help=f"{_SCHEDULERS}.")
WorkersOpt = typer.Option(
    None,
    "--workers",
    help="Worker processes (distributed, processes) or threads.",
    show_default=f"config run.workers = {RunConfig().workers}",
)
AddressOpt = typer.Option(
    None, "--address", help="tcp://host:port of a running dask scheduler (then distributed)."
)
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


def bdir_and_art(first: Path, second: Path) -> tuple[Path, Path]:
    """``(building directory, artefact root)`` from two positional paths in either order.

    Commands name the building directory first and the artefact root after it (``run BDIR
    --out ART``, ``locate BDIR ART``); the older order ``ART BDIR`` is still accepted: the
    building directory is the one holding ``building.toml``.
    """
    if not (Path(first) / "building.toml").is_file() and (Path(second) / "building.toml").is_file():
        return Path(second), Path(first)
    return Path(first), Path(second)


def config_or_exit(config: list[Path] | None, sets: list[str] | None):
    """The effective `pfsurvey.config.Config`, or exit 2 naming the bad value."""
    try:
        return load_config(config or [], sets or [])
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def fail(exc: Exception) -> None:
    """Exit 2 (bad usage, config or input) with one line naming the problem."""
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(2)


def ids_or_exit(option: str, what: str, values: str | Iterable[str] | None) -> None:
    """Exit 2 naming ``option`` unless every id in ``values`` is a valid ``what`` id.

    Ids from the command line are not trusted (docs/operations.md, "Threat model"): one such as
    ``../../B1/walks/w1`` would make a path outside the building or artefact root. Each is
    checked by `pfsurvey.io.building.validate_id` before any work.
    """
    from pfsurvey.errors import InputError
    from pfsurvey.io.building import validate_id

    if values is None:
        return
    for v in [values] if isinstance(values, str) else values:
        try:
            validate_id(v, what, option)
        except InputError as exc:
            fail(exc)


def setup_logging() -> None:
    """Warnings and errors to stderr, once per process."""
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        # distributed sets its own loggers to INFO; only warnings reach the user
        handler.setLevel(logging.WARNING)
        handler.setFormatter(logging.Formatter("%(levelname)s %(message)s"))
        root.addHandler(handler)
        root.setLevel(logging.WARNING)
