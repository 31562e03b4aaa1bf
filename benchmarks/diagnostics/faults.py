"""Fault-injection benchmark (issue 13): every published table survives every fault.

    python benchmarks/diagnostics/faults.py [--faults 50] [--seed 1] [--dir DIR] [--kinds k1,k2,...]

Simulates a small building (2 floors, 1 walk each, 90 s; PF2 with fewer particles so that
a recomputation takes seconds), runs it clean once with ``pfsurvey run`` (a LocalCluster
of 2 workers) and keeps every published table: trajectories, survey points, maps and the
fingerprint database. Then injects ``--faults`` random faults, each followed by a rerun:

- ``kill_run``: a random share of the cache is removed, the run is started and SIGKILLed
  (with its workers) at a random moment;
- ``kill_worker``: the same, but one worker process is SIGKILLed mid-run (dask retries);
- ``flip``: one random bit of one random byte of a random cached or published file;
- ``truncate``: a random cached or published file is cut at a random length;
- ``manifest``: a random cached artefact's manifest.json is deleted;
- ``disk_full``: the artefact root (less a random share of its cache) is copied onto a
  tmpfs with too little room and the run fails there; the tmpfs's contents are then
  copied to a roomy disk and rerun there (needs root for ``mount``; skipped with a note
  otherwise);
- ``gc_link``: links to a folder outside the root are put into the cache (as a stage, a
  shard and an entry folder), with a link loop (``ln -s . cache/<stage>/loop``), and
  ``pfsurvey gc`` runs: it must exit 0, leave the outside folder and the links as they
  were and keep every live entry;
- ``gc_race``: every artefact but ingest's and steps' is removed, a run with another
  steps config follows (so that the usual config's steps entries are unreferenced by the
  index), then the usual run in the background (it reuses those steps entries and
  recomputes everything that reads them), and ``pfsurvey gc``
  at a random moment (0-2 s) after the run took its lease (on code without leases: once
  it starts its workers): gc must be refused (exit 2,
  the run's lease) or find the run over (exit 0), and the run must exit 0;
- ``index``: an ``index/<building>.json`` is cut at a random length: gc must refuse
  (exit 2, naming it) and remove nothing.

After each fault the rerun must exit 0 and every published table must equal the clean
run's (the provenance table's creation time excepted).

Input and nightly faults (issue 24; `INPUT_KINDS`, each checks its own outcome):

- ``nightly_link``: a walk re-delivered to a nightly inbox as a link attack: a table that is
  a link to a file outside, a folder link inside the walk, an inbox entry that is itself a
  link to a folder outside, or a bad walk beside an inbox ``.rejected`` planted as a link
  to a folder outside. Nightly must exit 0 and refuse it, touch nothing outside and copy
  nothing of it into the building;
- ``nightly_crash``: a walk re-delivered (same content) and nightly killed (``os._exit``) at
  one step of absorbing it: before the copy, mid-copy, before the swap, before the
  building.toml write, before the move to ``.done``. The entry must still be in the inbox,
  and the next nightly must absorb it whole, list it once and leave no staging folder;
- ``same_size_mtime``: a walk.toml edited in place keeping its size and mtime; the rerun must
  recompute the walk with the new start, and after the edit is undone (the same way) the
  rerun must give the clean tables again.

Prints each fault and ``survived N of M``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from benchmarks.common.artefacts import (
    Role,
    database,
    published_products,
    read_role,
    role_records,
    run_records,
    stage_for,
)

REPO = Path(__file__).resolve().parents[2]
SETS = ["pf2.n_min=600", "pf2.n_max=2000", "pf1.baselines=", "pf2.ablations="]
KINDS = (
    "kill_run",
    "kill_worker",
    "flip",
    "truncate",
    "manifest",
    "disk_full",
    "gc_link",
    "gc_race",
    "index",
)
INPUT_KINDS = ("nightly_link", "nightly_crash", "same_size_mtime")  # issue 24, section below
PUBLISHED = (*published_products(), database()[0])


#: the other config of ``gc_race``: a new steps key for every walk
ALT_SETS = ["steps.step_length_m=0.76"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    return env


def _cmd(bdir: Path, art: Path, extra: list[str] | None = None) -> list[str]:
    cmd = [
        sys.executable,
        "-m",
        "pfsurvey",
        "run",
        str(bdir),
        "--out",
        str(art),
        "-q",
        "--workers",
        "2",
    ]
    for s in SETS + (extra or []):
        cmd += ["--set", s]
    return cmd


def run(bdir: Path, art: Path, timeout: float = 600, extra=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        _cmd(bdir, art, extra),
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
    )


def gc(art: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pfsurvey", "gc", str(art)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )


def _last(text: str) -> str:
    return text.strip().splitlines()[-1][:300] if text.strip() else ""


def fault_gc_link(art: Path, rng: random.Random, work: Path) -> tuple[str, str | None]:
    outside = Path(tempfile.mkdtemp(prefix="outside-", dir=work))
    for sub in ("ab/k", "cd/" + "e" * 32):
        (outside / sub).mkdir(parents=True)
        (outside / sub / "precious.txt").write_text(sub)
    for d in list(outside.rglob("*")) + [outside]:
        os.utime(d, (1, 1))  # older than any index: no mtime rule keeps them
    before = _tree(outside)
    stages = sorted(p for p in (art / "cache").iterdir() if p.is_dir() and not p.is_symlink())
    st = rng.choice(stages)
    shard = rng.choice(sorted(p for p in st.iterdir() if p.is_dir()))
    links = [
        art / "cache" / "zz-outside",
        st / "zz",
        shard / ("f" * 32),
        st / "loop",
    ]
    for link, target in zip(links, [outside, outside, outside / "ab" / "k", Path(".")]):
        os.symlink(target, link)
    live = _indexed_dirs(art)
    r = gc(art)
    problem = None
    if r.returncode != 0:
        problem = f"gc exit {r.returncode}: {_last(r.stderr)}"
    elif _tree(outside) != before:
        problem = "gc changed the folder outside the root"
    elif not all(os.path.islink(p) for p in links):
        problem = "gc removed a link"
    elif [d for d in live if not d.exists()]:
        problem = f"gc removed live entries: {[d for d in live if not d.exists()][:3]}"
    for link in links:
        if os.path.islink(link):
            os.unlink(link)
    shutil.rmtree(outside, ignore_errors=True)
    return f"links to outside in {st.name} (stage, shard, entry) and a loop; gc", problem


def _indexed_dirs(art: Path) -> list[Path]:
    """The cache folders the index references (what gc must keep)."""
    out = []
    for f in (art / "index").glob("*.json"):
        for r in json.loads(f.read_text())["tasks"]:
            for k in (r.get("key"), r.get("planned_key")):
                if k:
                    out.append(art / "cache" / r["stage"] / k[:2] / k)
    return sorted(d for d in set(out) if d.is_dir())


def _downstream_of_steps(art: Path) -> list[Path]:
    """The cache folders of every current task but ingest's and the steps' (what reads a
    walk's steps artefact, directly or not), from the index."""
    out = []
    upstream = (stage_for(Role.WALK_META), stage_for(Role.DEAD_RECKONING))
    for f in (art / "index").glob("*.json"):
        for r in json.loads(f.read_text())["tasks"]:
            if r["stage"] not in upstream and r.get("key"):
                out.append(art / "cache" / r["stage"] / r["key"][:2] / r["key"])
    return out


def fault_gc_race(bdir: Path, art: Path, rng: random.Random) -> tuple[str, str | None]:
    # the usual run must then reuse the usual steps entries (unreferenced once the alt run
    # is indexed, and not published, so no write renews their folders) and recompute what
    # reads them: gc deleting them would fail it
    for d in _downstream_of_steps(art):
        shutil.rmtree(d, ignore_errors=True)
    alt = run(bdir, art, extra=ALT_SETS)
    if alt.returncode:
        return "gc_race", f"run with {ALT_SETS} exit {alt.returncode}: {_last(alt.stderr)}"
    proc = subprocess.Popen(
        _cmd(bdir, art),
        env=_env(),
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    # the moment the run holds the root: its lease (or, without leases, once it planned
    # and starts its workers)
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 60:
        if list((art / "leases").glob("run-*.json")) or _descendants(proc.pid):
            break
        time.sleep(0.05)
    delay = rng.uniform(0.0, 2.0)
    time.sleep(delay)
    running = proc.poll() is None
    g = gc(art)
    _, err = proc.communicate(timeout=600)
    what = (
        f"gc {time.monotonic() - t0:.1f} s into a run "
        f"({'running' if running else 'finished'}): gc exit {g.returncode} ({_last(g.stderr)})"
    )
    if proc.returncode != 0:
        return what, f"the run exit {proc.returncode}: {_last(err)}"
    if g.returncode not in (0, 2) or (g.returncode == 2 and "in use by" not in g.stderr):
        return what, f"gc exit {g.returncode}: {_last(g.stderr)}"
    return what, None


def fault_index(art: Path, rng: random.Random) -> tuple[str, str | None]:
    f = rng.choice(sorted((art / "index").glob("*.json")))
    data = f.read_bytes()
    n = rng.randrange(len(data))
    f.write_bytes(data[:n])
    live = _artefact_dirs(art)
    r = gc(art)
    what = f"truncated {f.relative_to(art)} to {n}/{len(data)} bytes; gc exit {r.returncode}"
    if r.returncode != 2 or str(f) not in r.stderr:
        return what, f"gc exit {r.returncode}, expected 2 naming the file: {_last(r.stderr)}"
    if _artefact_dirs(art) != live:
        return what, "gc removed entries"
    return what, None


def published(art: Path) -> dict[str, pd.DataFrame]:
    """Every published table, by path (the fingerprint database by table)."""
    out: dict[str, pd.DataFrame] = {}
    for prod in published_products():
        for p in sorted((art / prod).rglob("*.parquet")):
            out[str(p.relative_to(art))] = pd.read_parquet(p)
    db, tables = database()
    for t in tables:
        d = art / db / t
        if d.exists():
            df = pd.read_parquet(d).drop(columns=["created_utc"], errors="ignore")
            for c in df.columns:
                if isinstance(df[c].dtype, pd.CategoricalDtype):
                    df[c] = df[c].astype(str)
            out[f"fingerprints/{t}"] = df.sort_values(list(df.columns)).reset_index(drop=True)
    return out


def same(a: dict[str, pd.DataFrame], b: dict[str, pd.DataFrame]) -> str | None:
    if set(a) != set(b):
        return f"tables differ: {sorted(set(a) ^ set(b))}"
    for k in a:
        try:
            pd.testing.assert_frame_equal(a[k], b[k])
        except AssertionError as exc:
            return f"{k}: {str(exc).splitlines()[0]}"
    return None


def _files(art: Path, rng: random.Random | None = None) -> list[Path]:
    """Cached or published files (real files, links not followed); with ``rng``, one of
    the two pools picked at random (half the faults hit published files)."""
    tops = ("cache",) + PUBLISHED
    if rng is not None:
        tops = ("cache",) if rng.random() < 0.5 else PUBLISHED
    out = []
    for top in tops:
        for root, dirs, files in os.walk(art / top):
            dirs[:] = [d for d in dirs if not d.startswith(".tmp")]
            out += [Path(root) / f for f in files if not os.path.islink(Path(root) / f)]
    return sorted(out)


def _artefact_dirs(art: Path) -> list[Path]:
    return sorted(p.parent for p in (art / "cache").glob("*/*/*/manifest.json"))


def _drop_some(art: Path, rng: random.Random) -> int:
    dirs = _artefact_dirs(art)
    k = max(1, int(len(dirs) * rng.uniform(0.1, 0.6)))
    for d in rng.sample(dirs, k):
        shutil.rmtree(d, ignore_errors=True)
    return k


def _descendants(pid: int) -> list[int]:
    import psutil

    try:
        return [c.pid for c in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _worker_pids(pid: int) -> list[int]:
    """Dask worker processes under the run ``pid``: children of its forkserver (forked
    workers share its command line), or spawned interpreters (``spawn_main``)."""
    import psutil

    out = []
    for c in _descendants(pid):
        try:
            p = psutil.Process(c)
            cmd = " ".join(p.cmdline())
            parent = p.parent()
            pcmd = " ".join(parent.cmdline()) if parent is not None else ""
            if ("forkserver" in cmd and "forkserver" in pcmd) or "spawn_main" in cmd:
                out.append(c)
        except psutil.NoSuchProcess:
            pass
    return out


def fault_kill(bdir, art, rng, worker: bool) -> str:
    n = _drop_some(art, rng)
    proc = subprocess.Popen(
        _cmd(bdir, art),
        env=_env(),
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    if worker:
        deadline = time.time() + 60
        pids: list[int] = []
        while time.time() < deadline and proc.poll() is None:
            pids = _worker_pids(proc.pid)
            if pids:
                break
            time.sleep(0.1)
        time.sleep(rng.uniform(0.0, 3.0))
        pids = _worker_pids(proc.pid) or pids
        victim = rng.choice(pids) if pids else None
        if victim is not None:
            try:
                os.kill(victim, signal.SIGKILL)
            except ProcessLookupError:
                victim = None
        rc = proc.wait(timeout=600)
        return f"dropped {n} artefacts, SIGKILL worker {victim} (run exit {rc})"
    delay = rng.uniform(0.3, 6.0)
    time.sleep(delay)
    alive = proc.poll() is None
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
    return f"dropped {n} artefacts, SIGKILL run after {delay:.1f} s" + (
        "" if alive else " (had finished)"
    )


def fault_flip(art, rng) -> str:
    f = rng.choice(_files(art, rng))
    data = bytearray(f.read_bytes())
    if not data:
        return f"flip: {f.relative_to(art)} is empty, nothing flipped"
    i = rng.randrange(len(data))
    bit = 1 << rng.randrange(8)
    data[i] ^= bit
    f.write_bytes(bytes(data))
    return f"flipped bit {bit:#04x} of byte {i}/{len(data)} in {f.relative_to(art)}"


def fault_truncate(art, rng) -> str:
    f = rng.choice(_files(art, rng))
    data = f.read_bytes()
    n = rng.randrange(len(data)) if data else 0
    f.write_bytes(data[:n])
    return f"truncated {f.relative_to(art)} to {n}/{len(data)} bytes"


def fault_manifest(art, rng) -> str:
    d = rng.choice(_artefact_dirs(art))
    (d / "manifest.json").unlink()
    return f"deleted {d.relative_to(art)}/manifest.json"


def fault_disk_full(bdir, art, rng, work: Path) -> tuple[str, Path | None]:
    """Returns (what happened, the new artefact root to rerun in) or (note, None) if skipped."""
    if os.geteuid() != 0:
        return "disk_full skipped: needs root to mount a tmpfs", None
    n = _drop_some(art, rng)
    used_kb = int(
        subprocess.run(["du", "-sk", str(art)], capture_output=True, text=True).stdout.split()[0]
    )
    mnt = Path(tempfile.mkdtemp(prefix="full-", dir=work))
    size_kb = used_kb + rng.randint(8, 160)  # about what is there now: the rerun cannot fit
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if r.returncode:
        return f"disk_full skipped: mount failed ({r.stderr.strip()})", None
    try:
        small = mnt / "art"
        try:
            shutil.copytree(art, small, symlinks=True)
        except shutil.Error:
            pass  # full already while copying: what fits is there, the run goes on
        rr = run(bdir, small)
        msg = rr.stderr.strip().splitlines()[-1] if rr.stderr.strip() else ""
        roomy = Path(tempfile.mkdtemp(prefix="roomy-", dir=work)) / "art"
        shutil.copytree(small, roomy, symlinks=True)
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)
    return (
        f"dropped {n} artefacts, ran on a {size_kb} kB tmpfs: exit {rr.returncode} "
        f"({msg[:160]}); copied to a roomy disk",
        roomy,
    )


# --------------------------------------------------------------------------- issue 24:
# nightly and input faults. Each function makes its fault, reruns and checks the outcome
# itself, and returns (what happened, the problem or None).


def _walk_ids(bdir: Path) -> list[str]:
    from pfsurvey.io.building import read_building

    return [w for w, _ in read_building(bdir).walks]


def _tree(d: Path) -> dict[str, bytes]:
    """Relative path -> bytes of every file under ``d`` (links not followed)."""
    out = {}
    for root, _dirs, files in os.walk(d):
        for f in files:
            p = Path(root) / f
            out[str(p.relative_to(d))] = b"<link>" if p.is_symlink() else p.read_bytes()
    return out


def _links_under(d: Path) -> list[str]:
    return [
        str(Path(root) / n)
        for root, dirs, files in os.walk(d)
        for n in dirs + files
        if (Path(root) / n).is_symlink()
    ]


def _manifest(work: Path, bdir: Path, art: Path, inbox: Path) -> Path:
    man = work / "nightly.toml"
    man.write_text(
        f'art = "{art}"\nworkers = 2\n\n[[building]]\nbdir = "{bdir}"\ninbox = "{inbox}"\n'
    )
    return man


def _nightly(man: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pfsurvey", "nightly", str(man), "-q"]
    for x in SETS:
        cmd += ["--set", x]
    return subprocess.run(
        cmd, env=_env(), capture_output=True, text=True, timeout=timeout, cwd=REPO
    )


def _last_line(r: subprocess.CompletedProcess) -> str:
    lines = r.stderr.strip().splitlines()
    return lines[-1][:300] if lines else ""


def _clean_inbox(inbox: Path) -> None:
    shutil.rmtree(inbox, ignore_errors=True)  # rmtree unlinks links, never follows them


def fault_nightly_link(bdir, art, rng, work, clean) -> tuple[str, str | None]:
    """Re-deliver a walk as a link attack; nightly must reject it and touch nothing."""
    from pfsurvey.io.building import walk_dir

    wid = rng.choice(_walk_ids(bdir))
    inbox, outside = work / "inbox", work / "outside"
    _clean_inbox(inbox)
    shutil.rmtree(outside, ignore_errors=True)
    outside.mkdir(parents=True)
    inbox.mkdir()
    secret = outside / "secret.txt"
    secret.write_text("root:x:0:0:pfsurvey-faults-secret\n")
    how = rng.choice(["file_link", "dir_link", "entry_link", "planted_rejected"])
    if how == "planted_rejected":  # the attacker's own .rejected, pointing outside
        shutil.copytree(walk_dir(bdir, wid), inbox / wid)
        (inbox / wid / "walk.toml").write_text('start_heading_rad = "north"\n')
        (inbox / ".rejected").symlink_to(outside, target_is_directory=True)
    elif how == "entry_link":
        shutil.copytree(walk_dir(bdir, wid), outside / wid)
        (inbox / wid).symlink_to(outside / wid, target_is_directory=True)
    else:
        shutil.copytree(walk_dir(bdir, wid), inbox / wid)
        if how == "file_link":
            name = rng.choice(sorted(p.name for p in (inbox / wid).glob("*.parquet")))
            (inbox / wid / name).unlink()
            (inbox / wid / name).symlink_to(secret)
        else:
            (inbox / wid / "more").symlink_to(outside, target_is_directory=True)
    before_out, before_bld = _tree(outside), _tree(bdir)
    r = _nightly(_manifest(work, bdir, art, inbox))
    what = f"{how} in a re-delivered {wid}: nightly exit {r.returncode}"
    problem = None
    if r.returncode != 0:
        problem = f"nightly exit {r.returncode}: {_last_line(r)}"
    elif how != "planted_rejected" and "REJECTED " + wid not in r.stderr:
        problem = "the entry was not rejected"
    elif how == "planted_rejected" and "not a folder (a link?)" not in r.stderr:
        problem = "the planted .rejected link was not refused"
    elif _tree(outside) != before_out:
        problem = "a file outside the inbox changed"
    elif _tree(bdir) != before_bld or _links_under(bdir):
        problem = "the building changed (or holds a link)"
    else:
        problem = same(clean, published(art))
    _clean_inbox(inbox)
    shutil.rmtree(outside, ignore_errors=True)
    return what, problem


#: where `fault_nightly_crash` kills nightly: step -> the function replaced by os._exit
CRASH_STEPS = {
    "before_copy": "copy_tree_nofollow",
    "mid_copy": None,  # the second fsync of the copy
    "before_swap": "replace_dir",
    "before_record": "record_walk",
    "before_done": "move_done",
}

_CRASH_CHILD = """
import os, sys
import pfsurvey.nightly as n
bdir, inbox, step, fn = sys.argv[1:5]
def die(*a, **k):
    os._exit(137)
if fn == "-":
    real, calls = os.fsync, []
    def fsync(fd):
        calls.append(fd)
        if len(calls) == 2:
            die()
        return real(fd)
    n.os.fsync = fsync
else:
    setattr(n, fn, die)
n.absorb_inbox(bdir, inbox)
"""


def fault_nightly_crash(bdir, art, rng, work, clean) -> tuple[str, str | None]:
    """Kill nightly at one step of absorbing a re-delivered walk; the next night must
    absorb it whole."""
    from pfsurvey.io.building import read_building, walk_dir

    wid = rng.choice(_walk_ids(bdir))
    step = rng.choice(sorted(CRASH_STEPS))
    inbox = work / "inbox"
    _clean_inbox(inbox)
    inbox.mkdir(parents=True)
    shutil.copytree(walk_dir(bdir, wid), inbox / wid)
    want = _tree(inbox / wid)
    child = subprocess.run(
        [sys.executable, "-c", _CRASH_CHILD, str(bdir), str(inbox), step, CRASH_STEPS[step] or "-"],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    what = f"nightly killed {step} of {wid} (exit {child.returncode})"
    problem = None
    if child.returncode != 137:
        problem = f"the crash did not happen: exit {child.returncode} {child.stderr[-300:]}"
    elif _tree(inbox / wid) != want:
        problem = "the inbox entry changed in the crash"
    if problem is None:
        r = _nightly(_manifest(work, bdir, art, inbox))
        listed = [w for w, _ in read_building(bdir).walks]
        leftovers = [p.name for p in (bdir / "walks").iterdir() if p.name.startswith(".")]
        if r.returncode != 0:
            problem = f"next nightly exit {r.returncode}: {_last_line(r)}"
        elif (inbox / wid).exists() or not list(inbox.glob(f".done/*/{wid}")):
            problem = "the entry was not moved to .done"
        elif _tree(walk_dir(bdir, wid)) != want:
            problem = "the walk in the building differs from the delivered one"
        elif listed.count(wid) != 1:
            problem = f"building.toml lists {wid} {listed.count(wid)} times"
        elif leftovers:
            problem = f"staging folders left: {leftovers}"
        else:
            problem = same(clean, published(art))
    _clean_inbox(inbox)
    return what, problem


def _edit_in_place(path: Path, data: bytes) -> None:
    """Write ``data`` (same size) over ``path`` in place and restore its mtime."""
    st = path.stat()
    time.sleep(0.05)  # let the coarse ctime clock tick
    with open(path, "r+b") as fh:
        fh.write(data)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def _ingest_start_x(art: Path, wid: str) -> tuple[str, float]:

    rec = next(t for t in role_records(run_records(art), Role.WALK_META) if t["walk"] == wid)
    return rec["status"], float(read_role(art, rec, Role.WALK_META)["start_x_m"].iloc[0])


def fault_same_size_mtime(bdir, art, rng, work, clean) -> tuple[str, str | None]:
    """Edit walk.toml in place keeping size and mtime: the rerun must see the edit."""
    import re

    from pfsurvey.io.building import walk_dir

    wid = rng.choice(_walk_ids(bdir))
    path = walk_dir(bdir, wid) / "walk.toml"
    old = path.read_bytes()
    m = re.search(rb"^start_x_m = (-?\d+)\.(\d)(\d)", old, re.M)
    if m is None:
        return f"{wid}: no start_x_m with two decimals", "cannot make the edit"
    digit = (int(m.group(3)) + rng.randint(1, 9)) % 10
    new = old[: m.start(3)] + str(digit).encode() + old[m.end(3) :]
    want = float(re.search(rb"^start_x_m = (\S+)", new, re.M).group(1))
    _edit_in_place(path, new)
    what = f"{wid}/walk.toml start_x_m edited in place to {want} (size and mtime kept)"
    r = run(bdir, art)
    problem = None
    if r.returncode != 0:
        problem = f"rerun exit {r.returncode}: {_last_line(r)}"
    else:
        # "cached" is right when an earlier fault made this very edit: the value decides
        status, got = _ingest_start_x(art, wid)
        if got != want:
            problem = f"stale cache: ingest {status} with start_x_m {got}, not {want}"
    _edit_in_place(path, old)
    r = run(bdir, art)
    if problem is None:
        problem = (
            f"rerun after undoing exit {r.returncode}: {_last_line(r)}"
            if r.returncode
            else same(clean, published(art))
        )
    return what, problem


INPUT_FAULTS = {
    "nightly_link": fault_nightly_link,
    "nightly_crash": fault_nightly_crash,
    "same_size_mtime": fault_same_size_mtime,
}


def _report(i: int, kind: str, t1: float, what: str, problem: str | None) -> None:
    """One fault's line: its number, kind, outcome, time and what was done (and what broke)."""
    print(
        f"{i + 1:3d} {kind:<11} {'ok  ' if problem is None else 'FAIL'} "
        f"{time.perf_counter() - t1:5.1f} s  {what}" + (f"\n      -> {problem}" if problem else ""),
        flush=True,
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--faults", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--kinds", default=",".join(KINDS + INPUT_KINDS))
    args = ap.parse_args()
    kinds = [k for k in args.kinds.split(",") if k]
    rng = random.Random(args.seed)
    work = args.dir or Path(tempfile.mkdtemp(prefix="pfsurvey-faults-"))
    work.mkdir(parents=True, exist_ok=True)
    print(
        f"# fault injection, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.node()}, {os.cpu_count()} cores, python {platform.python_version()}, "
        f"load {os.getloadavg()[0]:.1f}; work dir {work}",
        flush=True,
    )
    from pfsurvey.config import load_config
    from pfsurvey.sim.build import simulate_building

    bdir = work / "B"
    if not (bdir / "building.toml").exists():
        simulate_building(
            bdir,
            5,
            floors=2,
            walks_per_floor=1,
            duration_s=90.0,
            rate_hz=100,
            layout="small",
            cfg=load_config().sim,
        )
    art = work / "art"
    shutil.rmtree(art, ignore_errors=True)
    t0 = time.perf_counter()
    r = run(bdir, art)
    if r.returncode:
        print(r.stderr[-3000:])
        return 1
    clean = published(art)
    print(f"clean run: {time.perf_counter() - t0:.1f} s, {len(clean)} published tables", flush=True)
    survived = tried = skipped = 0
    t_all = time.perf_counter()
    for i in range(args.faults):
        kind = rng.choice(kinds)
        t1 = time.perf_counter()
        target = art
        if kind in INPUT_FAULTS:  # issue 24: the fault checks its own outcome
            what, problem = INPUT_FAULTS[kind](bdir, art, rng, work, clean)
            tried += 1
            survived += problem is None
            _report(i, kind, t1, what, problem)
            if problem is not None:
                shutil.rmtree(art, ignore_errors=True)
                run(bdir, art)
            continue
        pre: str | None = None  # what the fault's own checks found wrong
        if kind in ("kill_run", "kill_worker"):
            what = fault_kill(bdir, art, rng, worker=kind == "kill_worker")
        elif kind == "flip":
            what = fault_flip(art, rng)
        elif kind == "truncate":
            what = fault_truncate(art, rng)
        elif kind == "manifest":
            what = fault_manifest(art, rng)
        elif kind in ("gc_link", "gc_race", "index"):
            what, pre = (
                fault_gc_link(art, rng, work)
                if kind == "gc_link"
                else fault_gc_race(bdir, art, rng)
                if kind == "gc_race"
                else fault_index(art, rng)
            )
        else:
            what, roomy = fault_disk_full(bdir, art, rng, work)
            if roomy is None:
                skipped += 1
                print(f"{i + 1:3d} {kind:<11} {what}", flush=True)
                continue
            target = roomy
        rr = run(bdir, target)
        problem = (
            pre
            if pre is not None
            else None
            if rr.returncode == 0
            else (
                f"rerun exit {rr.returncode}: {rr.stderr.strip().splitlines()[-1][:300] if rr.stderr.strip() else ''}"
            )
        )
        if problem is None:
            try:
                problem = same(clean, published(target))
            except Exception as exc:  # noqa: BLE001 - unreadable published table
                problem = f"published tables unreadable: {type(exc).__name__}: {exc}"
        tried += 1
        survived += problem is None
        _report(i, kind, t1, what, problem)
        if target is not art:
            shutil.rmtree(art, ignore_errors=True)
            shutil.move(str(target), str(art))
            shutil.rmtree(target.parent, ignore_errors=True)
        if problem is not None:  # start the next fault from a clean state again
            shutil.rmtree(art, ignore_errors=True)
            run(bdir, art)
    print(
        f"\nsurvived {survived} of {tried}"
        + (f" ({skipped} disk_full skipped)" if skipped else "")
        + f" in {time.perf_counter() - t_all:.0f} s"
    )
    return 0 if survived == tried else 1


if __name__ == "__main__":
    sys.exit(main())
