"""Nightly re-survey: take each building's inbox of new walks, rerun what changed, publish.

A nightly manifest (TOML, see ``workflows/buildings.example.toml``)::

    art = "/srv/pfsurvey/art"          # artefact root, on a filesystem every worker reaches
    scheduler = "distributed"          # optional; or address = "tcp://scheduler:8786"
    workers = 2

    [[building]]
    bdir = "/srv/pfsurvey/buildings/hq"
    inbox = "/srv/pfsurvey/inbox/hq"    # optional

An inbox holds new or re-delivered walks, each a walk directory of the building format
(``walk.toml`` + sensor tables) named by its walk id. Its contents are not trusted: each
entry is handled on its own and validated (`check_entry`: a real folder with no links or
special files in it, a valid walk.toml on a known floor, sensor tables that pass the ingest
stage's checks). A good one is copied into the building without following links, swapped
in (a re-delivered id replaces the old walk whole), recorded in ``building.toml`` and only
then moved to ``<inbox>/.done/<stamp>/``, so a crash at any step loses nothing: the entry
is still in the inbox and the next night absorbs it again (`absorb_entry`). A bad entry
moves to ``<inbox>/.rejected/<stamp>/`` with the reason (``<id>/REJECTED.txt``, or
``<id>.REJECTED.txt`` beside an entry that is not a folder), and the others go on
(`.done` and `.rejected` must be real folders: an inbox where one is a link is not
absorbed, `inbox_dir`). The
pipeline then runs over every building: the cache keys make it recompute only the new or
changed walks and the floors and buildings they touch, and the fingerprint database is
republished per building as a new version behind atomically switched links
(`pfsurvey.pipeline.fingerprint_db`).
"""

from __future__ import annotations

import errno
import logging
import os
import shutil
import stat
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey.config import Config
from pfsurvey.errors import InputError, PFSurveyError
from pfsurvey.files import atomic_write_bytes, json_text, read_document, replace_dir
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    dumps_toml,
    read_building,
    read_walk_toml,
    validate_id,
    walk_dir,
)

__all__ = ["NightlyManifest", "read_manifest", "absorb_inbox", "run_nightly"]

log = logging.getLogger("pfsurvey")


@dataclass(frozen=True)
class NightlyManifest:
    art: Path
    buildings: tuple[tuple[Path, Path | None], ...]  # (bdir, inbox)
    scheduler: str | None = None
    workers: int | None = None
    address: str | None = None


def _manifest_text(path: Path, d: dict[str, Any], key: str, where: str = "") -> str | None:
    v = d.get(key)
    if v is not None and (not isinstance(v, str) or not v):
        raise InputError(path, f"{where}{key} must be a non-empty string, got {v!r}")
    return v


def read_manifest(path: str | Path) -> NightlyManifest:
    """Read and validate a nightly manifest; relative paths are taken from its folder.

    Raises
    ------
    InputError
        Naming the file and the key: an unknown key, a missing ``art`` or ``[[building]]``,
        a path that is not a string, ``workers`` that is not a positive integer.
    """
    path = Path(path)
    d = read_document(path, "toml", missing="manifest not found")
    unknown = set(d) - {"art", "scheduler", "workers", "address", "building"}
    if unknown:
        raise InputError(path, f"unknown keys {sorted(unknown)}")
    if "art" not in d or not d.get("building"):
        raise InputError(path, "needs art = ... and at least one [[building]]")
    if not isinstance(d["building"], list) or not all(isinstance(b, dict) for b in d["building"]):
        raise InputError(path, "building must be an array of tables ([[building]])")
    workers = d.get("workers")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InputError(path, f"workers must be a positive integer, got {workers!r}")
    base = path.parent

    def p(v: str) -> Path:
        return (base / v).resolve() if not Path(v).is_absolute() else Path(v)

    art = _manifest_text(path, d, "art")
    assert art is not None  # present, checked above
    blds = []
    for i, b in enumerate(d["building"]):
        if "bdir" not in b or set(b) - {"bdir", "inbox"}:
            raise InputError(path, f"building[{i}] needs bdir (and optionally inbox), nothing else")
        bdir = _manifest_text(path, b, "bdir", f"building[{i}].")
        inbox = _manifest_text(path, b, "inbox", f"building[{i}].")
        assert bdir is not None
        blds.append((p(bdir), p(inbox) if inbox else None))
    return NightlyManifest(
        art=p(art),
        buildings=tuple(blds),
        scheduler=_manifest_text(path, d, "scheduler"),
        workers=workers,
        address=_manifest_text(path, d, "address"),
    )


@dataclass
class InboxReport:
    building: str
    added: list[str] = field(default_factory=list)
    replaced: list[str] = field(default_factory=list)
    rejected: list[tuple[str, str]] = field(default_factory=list)
    #: why absorbing stopped before the inbox was through (e.g. a read-only building); the
    #: entries not yet absorbed stay in the inbox for the next night
    error: str | None = None


#: prefixes of the folders nightly assembles and swaps walks through, beside the walks
STAGING_PREFIXES = (".in-", ".old-")


def _free(path: Path) -> Path:
    """``path``, or ``path`` with a ``.N`` suffix when that name is taken."""
    n, out = 1, path
    while os.path.lexists(out):
        out = path.with_name(f"{path.name}.{n}")
        n += 1
    return out


def inbox_dir(inbox: Path, *parts: str, make: bool = True) -> Path:
    """``inbox/<parts>``, each level a real folder (made when missing; with ``make`` false,
    only the levels that exist are checked).

    The inbox is not trusted: a ``.done`` or ``.rejected`` (or a stamp folder below it)
    planted as a link would make nightly move entries and write reasons outside it.

    Raises
    ------
    InputError
        Naming the level that exists as a link or as something other than a folder.
    """
    d = inbox
    for part in parts:
        d = d / part
        if not make and not os.path.lexists(d):
            break
        try:
            os.mkdir(d)
        except FileExistsError:
            if not stat.S_ISDIR(os.lstat(d).st_mode):
                raise InputError(
                    d, "not a folder (a link?): nightly will not move entries through it"
                ) from None
    return d


def _refuse_links(entry: Path) -> None:
    """Raise an `InputError` naming the first link or special file in (or as) ``entry``.

    Inbox contents are not trusted: a link would make nightly read (and copy into the
    building) whatever it points at, outside the inbox.
    """
    st = os.lstat(entry)
    if stat.S_ISLNK(st.st_mode):
        raise InputError(
            entry, f"is a symbolic link (to {os.readlink(entry)}): inbox walks must be folders"
        )
    if not stat.S_ISDIR(st.st_mode):
        raise InputError(entry, "not a walk folder (walk.toml and sensor tables)")
    for root, dirs, files in os.walk(entry, followlinks=False):
        for name in sorted(dirs + files):
            p = Path(root) / name
            mode = os.lstat(p).st_mode
            if stat.S_ISLNK(mode):
                raise InputError(
                    p, f"is a symbolic link (to {os.readlink(p)}): links are refused in inbox walks"
                )
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise InputError(p, "not a regular file: refused in inbox walks")


def check_entry(entry: Path, meta: BuildingMeta) -> WalkMeta:
    """Validate one inbox entry as a walk of the building ``meta``.

    The entry must be a real folder without links or special files, named by a valid walk
    id, with a walk.toml on one of the building's floors, and sensor tables that pass the
    ingest stage's checks (`pfsurvey.tasks.ingest.read_walk_tables`).

    Raises
    ------
    InputError
        Naming the file and what is wrong.
    """
    from pfsurvey.tasks.ingest import read_walk_tables

    _refuse_links(entry)
    wid = validate_id(entry.name, "walk", entry)
    wm = read_walk_toml(entry / "walk.toml")
    if wm.id != wid:
        raise InputError(entry / "walk.toml", f"id {wm.id!r} differs from folder {wid!r}")
    if wm.floor not in meta.floors:
        raise InputError(
            entry / "walk.toml",
            f"unknown floor {wm.floor!r} (building has {', '.join(meta.floors)})",
        )
    read_walk_tables(entry, lambda msg: None)
    return wm


def copy_tree_nofollow(src: Path, dst: Path) -> None:
    """Copy the folder ``src`` to the new folder ``dst``, regular files and folders only,
    never through a link; each file is synced before the copy counts as done.

    Raises
    ------
    InputError
        Naming the path when a link or special file is met (one may appear after
        `check_entry`: the inbox is not ours).
    """
    os.mkdir(dst)
    for name in sorted(os.listdir(src)):
        s, d = src / name, dst / name
        mode = os.lstat(s).st_mode
        if stat.S_ISDIR(mode):
            copy_tree_nofollow(s, d)
            continue
        if not stat.S_ISREG(mode):
            raise InputError(s, "not a regular file (a link?): refused in inbox walks")
        try:
            fd = os.open(s, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise InputError(s, "is a symbolic link: refused in inbox walks") from None
            raise
        with os.fdopen(fd, "rb") as fi:
            if not stat.S_ISREG(os.fstat(fi.fileno()).st_mode):
                raise InputError(s, "not a regular file: refused in inbox walks")
            with open(d, "xb") as fo:
                shutil.copyfileobj(fi, fo, 1 << 20)
                fo.flush()
                os.fsync(fo.fileno())
        os.utime(d, ns=(os.lstat(s).st_atime_ns, os.lstat(s).st_mtime_ns))


def record_walk(bdir: Path, wid: str, floor: str) -> None:
    """List walk ``wid`` on ``floor`` in building.toml (atomically rewritten), keeping every
    other key as it is, the walk entry's own extra keys included."""
    path = Path(bdir) / "building.toml"
    d = read_document(path, "toml")
    walks = [dict(w) for w in d.get("walks", [])]
    for w in walks:
        if w.get("id") == wid:
            w["floor"] = floor
            break
    else:
        walks.append({"id": wid, "floor": floor})
    d["walks"] = walks
    atomic_write_bytes(path, dumps_toml(d).encode())


def _reject(inbox: Path, stamp: str, entry: Path, reason: str) -> None:
    """Move ``entry`` (a link moves as a link) to ``.rejected/<stamp>/`` with the reason:
    ``<id>/REJECTED.txt`` for a folder, ``<id>.REJECTED.txt`` beside anything else."""
    dest = _free(inbox_dir(inbox, ".rejected", stamp) / entry.name)
    os.rename(entry, dest)
    is_dir = stat.S_ISDIR(os.lstat(dest).st_mode)
    note = dest / "REJECTED.txt" if is_dir else dest.with_name(dest.name + ".REJECTED.txt")
    atomic_write_bytes(note, (reason + "\n").encode())  # replaces a link, never follows it


def _clear_staging(bdir: Path) -> None:
    """Remove the staging and swapped-out folders a crashed nightly left beside the walks
    (their inbox entries are still in the inbox, or their walk is in place)."""
    walks = Path(bdir) / "walks"
    if not walks.is_dir():
        return
    for p in walks.iterdir():
        if p.name.startswith(STAGING_PREFIXES) and not p.is_symlink() and p.is_dir():
            shutil.rmtree(p)


def absorb_entry(bdir: Path, inbox: Path, entry: Path, wm: WalkMeta, stamp: str) -> None:
    """Absorb one checked inbox walk, in an order a crash at any point loses nothing by:

    1. copy it to a staging folder beside the walks (`copy_tree_nofollow`);
    2. swap the staging folder in as the walk (`pfsurvey.files.replace_dir`);
    3. list it in building.toml (`record_walk`, an atomic rewrite);
    4. move the inbox entry to ``.done/<stamp>/``.

    Until step 4 the entry is still in the inbox, and the next night absorbs it again
    (same content, same cache keys: nothing is recomputed twice).
    """
    target = walk_dir(bdir, wm.id)
    staging = target.with_name(f".in-{wm.id}-{stamp}")
    if staging.exists():
        shutil.rmtree(staging)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        copy_tree_nofollow(entry, staging)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    replace_dir(staging, target, old=target.with_name(f".old-{wm.id}-{stamp}"))
    record_walk(bdir, wm.id, wm.floor)
    move_done(inbox, stamp, entry)


def move_done(inbox: Path, stamp: str, entry: Path) -> Path:
    """Move an absorbed inbox entry to ``.done/<stamp>/`` (the last step of absorbing)."""
    done = _free(inbox_dir(inbox, ".done", stamp) / entry.name)
    os.rename(entry, done)
    return done


def _why(exc: Exception, entry: Path) -> str:
    if isinstance(exc, PFSurveyError):
        return str(exc)
    return f"{entry}: {type(exc).__name__}: {exc}"  # a reader bug must not block the inbox


def absorb_inbox(bdir: str | Path, inbox: str | Path, stamp: str | None = None) -> InboxReport:
    """Absorb the inbox's walks into the building directory, each on its own.

    A good entry is absorbed (`absorb_entry`); a bad one (`check_entry` fails: a link, a
    bad walk.toml, an implausible sensor table, ...) moves to ``.rejected/<stamp>/`` with
    the reason, and the others go on. A failure to write the building (read-only, disk
    full) stops absorbing and is reported in ``error``; what is left stays in the inbox.
    """
    bdir, inbox = Path(bdir), Path(inbox)
    meta = read_building(bdir)
    rep = InboxReport(building=meta.id)
    if not inbox.is_dir():
        return rep
    stamp = stamp or time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    listed = {w for w, _ in meta.walks}
    try:
        _clear_staging(bdir)
        for own in (".done", ".rejected"):
            inbox_dir(inbox, own, stamp, make=False)
    except (OSError, InputError) as exc:
        rep.error = f"{exc}; nothing absorbed from {inbox}"
        log.warning("%s", rep.error)
        return rep
    for entry in sorted(inbox.iterdir()):
        if entry.name.startswith("."):
            continue
        try:
            wm = check_entry(entry, meta)
        except Exception as exc:  # noqa: BLE001 - one bad entry never blocks the others
            reason = _why(exc, entry)
        else:
            try:
                absorb_entry(bdir, inbox, entry, wm, stamp)
            except InputError as exc:  # a link met while copying
                reason = str(exc)
            except OSError as exc:
                rep.error = f"{bdir}: cannot absorb {entry.name} ({exc}); it stays in the inbox"
                log.warning("%s", rep.error)
                break
            else:
                (rep.replaced if wm.id in listed else rep.added).append(wm.id)
                listed.add(wm.id)
                continue
        try:
            _reject(inbox, stamp, entry, reason)
        except (OSError, InputError) as exc:
            reason += f" (could not move it to .rejected: {exc})"
        rep.rejected.append((entry.name, reason))
    return rep


def run_nightly(
    manifest: str | Path, config: Config | None = None, progress=None
) -> dict[str, Any]:
    """Absorb every inbox, run the pipeline over all buildings, write ``<art>/nightly.json``.

    Returns
    -------
    dict
        ``{"inbox": [...], "counts": {...}, "failed": [...], "elapsed_s": ...}``.
    """
    from pfsurvey.pipeline.graph import run_pipeline

    t0 = time.perf_counter()
    m = read_manifest(manifest)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    inbox_reports = []
    for bdir, inbox in m.buildings:
        if inbox is not None:
            try:
                r = absorb_inbox(bdir, inbox, stamp)
                inbox_reports.append(
                    {
                        "building": r.building,
                        "added": r.added,
                        "replaced": r.replaced,
                        "rejected": r.rejected,
                    }
                    | ({"error": r.error} if r.error else {})
                )
            except InputError as exc:  # the building itself is broken: reported by the run
                inbox_reports.append({"building": str(bdir), "error": str(exc)})
    res = run_pipeline(
        [b for b, _ in m.buildings],
        m.art,
        config,
        scheduler=m.scheduler,
        workers=m.workers,
        address=m.address,
        progress=progress,
    )
    doc = {
        "stamp": stamp,
        "inbox": inbox_reports,
        "counts": res.counts,
        "failed": [
            {k: r.get(k) for k in ("stage", "building", "floor", "walk", "error")}
            for r in res.failed
            if not r.get("upstream_failed")
        ],
        "elapsed_s": round(time.perf_counter() - t0, 3),
    }
    atomic_write_bytes(m.art / "nightly.json", json_text(doc, indent=1).encode())
    return doc
