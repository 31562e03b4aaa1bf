"""Leases on an artefact root: who is using it now.

So that ``gc`` never removes what a running ``run`` or ``report`` reads.

Each holder writes one small file (atomically) and removes it when it is done::

    <art>/leases/<kind>-<host>-<pid>-<random>.json   kind, pid, host, started, proc

``run`` and ``report`` hold a *reader* lease; ``gc`` holds a *gc* lease. The protocol is
write first, then look: a reader writes its lease and then waits while a live gc lease is
there; gc writes its lease and then refuses (`RootBusy`) when any other live lease is
there. Whichever order two of them write in, at least one sees the other, so gc never
deletes while a reader runs.

A lease is stale when its process is gone: same host, and no process with that pid (or
one started at another time, the pid reused). Stale leases are ignored and removed. A
lease of another host cannot be checked and counts as live; an unreadable lease file counts
as live too (the messages name it, to be removed by hand when no process holds it).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import tempfile
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pfsurvey.errors import PFSurveyError

__all__ = [
    "Lease",
    "RootBusy",
    "OutputError",
    "acquire",
    "live_leases",
    "reader_lease",
    "gc_lease",
    "process_alive",
    "proc_token",
    "temp_dir_name",
    "stale_temp_dirs",
    "LEASES",
]

log = logging.getLogger("pfsurvey")

LEASES = "leases"
READERS = ("run", "report")
#: the temp folders `pfsurvey report` writes its report into and moves the old one to
REPORT_TEMPS = (".report-tmp-", ".report-old-")


class RootBusy(PFSurveyError):
    """Another process holds the artefact root (gc while a run or report is active)."""


class OutputError(PFSurveyError):
    """The artefact folder cannot be written (exit 2, before any work)."""


@dataclass(frozen=True)
class Lease:
    """One lease file and what it says (``pid`` None: unreadable)."""

    path: Path
    kind: str
    pid: int | None = None
    host: str | None = None
    started: float | None = None
    proc: str | None = None

    def describe(self) -> str:
        if self.pid is None:
            return f"unreadable lease {self.path} (remove it if no process holds it)"
        when = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(self.started or 0))
        return f"{self.kind} (pid {self.pid} on {self.host}, since {when}; lease {self.path})"

    def release(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)


def _host() -> str:
    return socket.gethostname()


def _linux_stat(pid: int) -> tuple[str, str] | None:
    """(state, start time in clock ticks since boot) of ``pid`` from ``/proc``; None when
    there is no such process. OSError where there is no ``/proc``."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        if not os.path.isdir("/proc/self"):
            raise
        return None
    rest = stat.rsplit(")", 1)[1].split()  # the command name in (...) may hold spaces
    return rest[0], rest[19]


def proc_token(pid: int) -> str | None:
    """What tells process ``pid`` from a later one given the same pid: its start time."""
    try:
        st = _linux_stat(pid)
        return None if st is None else f"linux:{st[1]}"
    except OSError:
        pass
    try:
        import psutil

        return f"psutil:{psutil.Process(pid).create_time():.2f}"
    except Exception:  # noqa: BLE001 - no psutil, or no such process
        return None


def process_alive(pid: int, token: str | None = None) -> bool:
    """Whether process ``pid`` of this host runs (and, given its `proc_token`, is the same
    process: a reused pid has another start time). A zombie counts as gone."""
    try:
        st = _linux_stat(pid)
        if st is None or st[0] in ("Z", "X"):
            return False
        return token is None or not token.startswith("linux:") or token == f"linux:{st[1]}"
    except OSError:
        pass
    try:
        import psutil
    except ImportError:  # pragma: no cover - distributed depends on psutil
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    try:
        p = psutil.Process(pid)
        if token is not None and token != f"psutil:{p.create_time():.2f}":
            return False
        return p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False
    except psutil.Error:  # access denied: someone's live process
        return True


def _read(path: Path) -> Lease:
    kind = path.name.split("-", 1)[0]
    try:
        d = json.loads(path.read_bytes())
        return Lease(
            path=path,
            kind=str(d["kind"]),
            pid=int(d["pid"]),
            host=str(d["host"]),
            started=float(d["started"]),
            proc=None if d.get("proc") is None else str(d["proc"]),
        )
    except (OSError, ValueError, KeyError, TypeError):
        return Lease(path=path, kind=kind)


def is_stale(lease: Lease) -> bool:
    """True when the lease's process is known to be gone (this host only)."""
    if lease.pid is None or lease.host != _host():
        return False
    return not process_alive(lease.pid, lease.proc)


def live_leases(art: str | Path, exclude: Lease | None = None) -> list[Lease]:
    """The live leases on ``art`` (less ``exclude``); stale ones are removed on the way."""
    d = Path(art) / LEASES
    out = []
    try:
        paths = sorted(d.glob("*.json"))
    except OSError:
        return []
    for p in paths:
        if exclude is not None and p == exclude.path:
            continue
        if os.path.islink(p):  # not written by pfsurvey: never followed, counts as live
            out.append(Lease(path=p, kind="unknown"))
            continue
        lease = _read(p)
        if lease.pid is None and not p.exists():
            continue  # released while we looked
        if is_stale(lease):
            log.info("%s: stale lease of a gone process, removed", p)
            lease.release()
            continue
        out.append(lease)
    return out


def _write(path: Path, data: bytes) -> None:
    """Write ``path`` whole or not at all (temp file, then rename); no fsync: a lease
    outlives no crash that would lose it (its process is gone then)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes 0600: another user's gc must read it
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def acquire(art: str | Path, kind: str) -> Lease:
    """Write this process's lease of ``kind`` on ``art``.

    Raises
    ------
    OutputError
        The root cannot be written (read-only, full, missing permissions): one line naming
        the folder.
    """
    pid = os.getpid()
    host = _host()
    d = Path(art) / LEASES
    path = d / f"{kind}-{host}-{pid}-{uuid.uuid4().hex[:8]}.json"
    body = {
        "kind": kind,
        "pid": pid,
        "host": host,
        "started": time.time(),
        "proc": proc_token(pid),
    }
    try:
        d.mkdir(parents=True, exist_ok=True)
        _write(path, json.dumps(body).encode())
    except OSError as exc:
        where = exc.filename or d
        raise OutputError(
            f"{where}: cannot write the artefact folder ({exc.strerror or exc})"
        ) from None
    return _read(path)


@contextlib.contextmanager
def reader_lease(
    art: str | Path, kind: str = "run", wait_s: float = 600.0, poll_s: float = 0.2
) -> Iterator[Lease]:
    """Hold a reader lease (``run``, ``report``) on ``art`` for the ``with`` block; first
    wait while a gc holds the root.

    Raises
    ------
    RootBusy
        A gc still holds the root after ``wait_s`` seconds.
    OutputError
        The lease cannot be written.
    """
    lease = acquire(art, kind)
    try:
        deadline = time.monotonic() + wait_s
        said = False
        while gcs := [x for x in live_leases(art, exclude=lease) if x.kind not in READERS]:
            if time.monotonic() > deadline:
                raise RootBusy(
                    f"{art}: held by {gcs[0].describe()} for over {wait_s:g} s; "
                    f"{kind} did not start"
                )
            if not said:
                log.warning("%s: waiting for %s to finish", art, gcs[0].describe())
                said = True
            time.sleep(poll_s)
        yield lease
    finally:
        lease.release()


@contextlib.contextmanager
def gc_lease(art: str | Path) -> Iterator[Lease]:
    """Hold the gc lease on ``art``: refused while any other live lease is there.

    Raises
    ------
    RootBusy
        Naming the lease (a run or report in progress, another gc).
    """
    lease = acquire(art, "gc")
    try:
        others = live_leases(art, exclude=lease)
        if others:
            raise RootBusy(
                f"{art}: in use by {others[0].describe()}"
                + (f" and {len(others) - 1} more" if len(others) > 1 else "")
                + "; gc removes nothing while a run or report is active, retry when it ends"
            )
        yield lease
    finally:
        lease.release()


def temp_dir_name(prefix: str) -> str:
    """A temp folder's name that says which process owns it (`stale_temp_dirs`)."""
    return f"{prefix}{os.getpid()}-{_host()}"


def _owner(name: str, prefix: str) -> tuple[int, str] | None:
    """(pid, host) from a temp folder's name; a name without a host (written before the
    host was added) belongs to this host."""
    rest = name[len(prefix) :]
    pid, _, host = rest.partition("-")
    if not pid.isdigit():
        return None
    return int(pid), host or _host()


def stale_temp_dirs(art: str | Path) -> list[Path]:
    """The report temp folders under ``art`` whose process (on this host) is gone: real
    folders only, never a link."""
    out = []
    try:
        entries = list(os.scandir(art))
    except OSError:
        return []
    for e in entries:
        prefix = next((p for p in REPORT_TEMPS if e.name.startswith(p)), None)
        if prefix is None or not e.is_dir(follow_symlinks=False):
            continue
        owner = _owner(e.name, prefix)
        if owner is not None and owner[1] == _host() and not process_alive(owner[0]):
            out.append(Path(e.path))
    return sorted(out)
