"""Content-addressed artefact store with atomic, manifest-last writes.

Layout under the artefact root ``<art>``::

    <art>/cache/<stage>/<key[:2]>/<key>/<table>.parquet
    <art>/cache/<stage>/<key[:2]>/<key>/manifest.json     written last

An artefact directory is assembled in a private temp directory beside its final place;
the manifest is written into it last and the directory is then renamed into place in one
``os.rename``. A directory without a manifest (a crash, or a foreign copy) is treated as
absent, so a reader never sees a partial artefact. When two runs produce the same key at
once, the first rename wins and the other discards its copy: same key, same content.

Integrity: the manifest records, for every table file, its size, a BLAKE2b-128 content
hash and the file's stat signature right after it was written (size, mtime, ctime, inode;
renaming the directory into place changes none of them), and a digest of itself. Before an
artefact is reused, `lookup` checks every file: a missing file or a wrong size fails at
once; a file whose stat signature is unchanged since it was written is trusted without
reading it (the no-op rerun of a 100-walk building stays a few thousand ``stat`` calls); any
other file is hashed (a copied cache, an edited file) and passes only with the recorded
hash, which is then remembered by stat signature in ``<art>/cache/verified.json``. A damaged
artefact counts as missing: `lookup` warns naming the file and returns None, and the task
is recomputed into the same place.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import tempfile
import threading
import time
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from pfsurvey.files import atomic_write_bytes, hash_file, write_table

__all__ = [
    "ArtefactStore",
    "Manifest",
    "hash_file",
    "hash_files",
    "MANIFEST",
    "file_record",
    "check_file",
    "same_tables",
]

MANIFEST = "manifest.json"

log = logging.getLogger("pfsurvey")

#: damaged files already warned about by this process (a task looked up in the driver and
#: again in a worker of the same process is named once)
_WARNED: set[str] = set()


#: the verified-files memo of each cache, shared by the stores of one process
_MEMOS: dict[Path, _StatHashCache] = {}
_MEMO_LOCK = threading.Lock()


def _sig(st: os.stat_result) -> list[int]:
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]


def memo_sig(st: os.stat_result) -> list[int]:
    """The stat signature a hash memo entry is valid for: size, mtime, ctime, inode and
    device. An in-place edit that restores size and mtime still moves ctime (which no
    user call can set back), and a file replaced by another moves the inode."""
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]


def file_record(path: str | Path) -> dict[str, Any]:
    """Size, content hash and stat signature of a file just written (for a manifest)."""
    digest = hash_file(path)
    return {"size": os.stat(path).st_size, "blake2b": digest, "sig": _sig(os.stat(path))}


def check_file(path: Path, rec: dict[str, Any], memo: _StatHashCache | None = None) -> str | None:
    """None when ``path`` matches its record, else what is wrong with it."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    try:
        size, digest, sig = int(rec["size"]), str(rec["blake2b"]), list(rec.get("sig") or [])
    except (KeyError, TypeError, ValueError):
        return "no valid integrity record"
    if st.st_size != size:
        return f"size {st.st_size} bytes, expected {size}"
    if sig == _sig(st):
        return None  # untouched since it was written
    try:
        got = memo.get(path, memo_sig(st)) if memo is not None else hash_file(path)
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    if got != digest:
        if memo is not None:
            memo.forget(path)
        return "content hash differs from the manifest"
    return None


class _StatHashCache:
    """Per-process memo of file hashes keyed by path and `memo_sig` (size, mtime, ctime,
    inode, device: the manifests' checks and more).

    Persisted to ``<art>/cache/filehashes.json`` so a no-op rerun does not re-read every
    raw input; the file is rewritten atomically and a lost update only costs a re-hash.
    """

    def __init__(self, path: Path):
        self.path = path
        self.lock = threading.Lock()
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            data = {}
        self.data: dict[str, Any] = data if isinstance(data, dict) else {}
        self.dirty = False

    def get(self, f: Path, sig: list[int] | None = None) -> str:
        if sig is None:
            sig = memo_sig(f.stat())
        k = str(f.resolve())
        with self.lock:
            hit = self.data.get(k)
            # a damaged memo entry is a miss, never an error
            if (
                isinstance(hit, list)
                and len(hit) == 2
                and hit[0] == sig
                and isinstance(hit[1], str)
            ):
                return hit[1]
        digest = hash_file(f)
        with self.lock:
            self.data[k] = [sig, digest]
            self.dirty = True
        return digest

    def forget(self, f: Path) -> None:
        with self.lock:
            if self.data.pop(str(f.resolve()), None) is not None:
                self.dirty = True

    def save(self) -> None:
        with self.lock:
            if not self.dirty:
                return
            try:
                atomic_write_bytes(self.path, json.dumps(self.data).encode())
            except OSError:
                return  # a memo only: a read-only or full cache costs re-hashing next time
            self.dirty = False


def hash_files(paths: Iterable[Path], hasher=hash_file) -> str:
    """One digest over files (by name relative to their common parent and bytes)."""
    h = hashlib.blake2b(digest_size=16)
    for p in sorted(Path(x) for x in paths):
        h.update(p.name.encode())
        h.update(hasher(p).encode())
    return h.hexdigest()


@dataclass(frozen=True)
class Manifest:
    """What an artefact directory holds; its presence marks the artefact complete."""

    stage: str
    key: str
    status: str  # "ok" or "skipped"
    tables: tuple[str, ...]
    created: float
    elapsed_s: float
    notes: dict[str, Any]
    identity: dict[str, Any]
    #: file name -> {"size", "blake2b", "sig"} (see `file_record`)
    files: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    def to_json(self) -> bytes:
        body = json.loads(
            json.dumps(
                {
                    "stage": self.stage,
                    "key": self.key,
                    "status": self.status,
                    "tables": list(self.tables),
                    "created": self.created,
                    "elapsed_s": self.elapsed_s,
                    "notes": self.notes,
                    "identity": self.identity,
                    "files": self.files,
                },
                default=str,
            )
        )
        body["digest"] = _body_digest(body)
        return json.dumps(body, indent=1).encode()

    @classmethod
    def from_json(cls, data: bytes) -> Manifest:
        """Parse a manifest; ValueError when it is malformed or fails its own digest."""
        try:
            d = json.loads(data)
            if not isinstance(d, dict) or d.get("digest") != _body_digest(d):
                raise ValueError("manifest digest mismatch")
            tables = d["tables"]
            files = d["files"]
            if not isinstance(tables, list) or not isinstance(files, dict):
                raise ValueError("malformed manifest")
            return cls(
                stage=d["stage"],
                key=d["key"],
                status=d["status"],
                tables=tuple(str(t) for t in tables),
                created=d["created"],
                elapsed_s=d["elapsed_s"],
                notes=d.get("notes", {}),
                identity=d.get("identity", {}),
                files=files,
            )
        except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"malformed manifest: {exc}") from None


def same_tables(a: Manifest, b: Manifest) -> bool:
    """True when two manifests record the same status and byte-identical tables."""

    def digests(m: Manifest) -> dict[str, Any]:
        return {n: r.get("blake2b") if isinstance(r, dict) else None for n, r in m.files.items()}

    return a.status == b.status and a.tables == b.tables and digests(a) == digests(b)


def _body_digest(d: dict[str, Any]) -> str:
    body = {k: v for k, v in d.items() if k != "digest"}
    return hashlib.blake2b(json.dumps(body, sort_keys=True).encode(), digest_size=16).hexdigest()


class ArtefactStore:
    """The cache under ``<art>/cache``."""

    def __init__(self, root: str | Path, readonly: bool = False):
        self.root = Path(root)
        self.cache = self.root / "cache"
        #: read only (``run --dry-run``): no folder made, no hash memo saved
        self.readonly = readonly
        if not readonly:
            self.cache.mkdir(parents=True, exist_ok=True)
        self._hashes: _StatHashCache | None = None  # loaded on first use: only planning hashes
        self._verified_memo: _StatHashCache | None = None  # artefact files hashed and found good
        #: warnings about damaged artefacts met by `lookup`
        self.damaged: list[str] = []

    def _hash_cache(self) -> _StatHashCache:
        if self._hashes is None:
            self._hashes = _StatHashCache(self.cache / "filehashes.json")
        return self._hashes

    def hash_inputs(self, paths: Iterable[Path]) -> str:
        return hash_files(paths, hasher=self._hash_cache().get)

    def save_hashes(self) -> None:
        if self._hashes is not None and not self.readonly:
            self._hashes.save()

    def dir_for(self, stage: str, key: str) -> Path:
        return self.cache / stage / key[:2] / key

    def _verified(self) -> _StatHashCache:
        if self._verified_memo is None:  # one per process and cache: tasks share it
            path = self.cache / "verified.json"
            with _MEMO_LOCK:
                if path not in _MEMOS:
                    _MEMOS[path] = _StatHashCache(path)
                self._verified_memo = _MEMOS[path]
        return self._verified_memo

    def lookup(self, stage: str, key: str, verify: bool = True) -> Manifest | None:
        """The manifest of a complete, intact artefact, or None (absent, partial, damaged).

        A damaged artefact (a manifest that fails its digest, a table file missing, of the
        wrong size or with the wrong content hash) is named in a warning and in
        ``self.damaged``, and counts as absent: its task is recomputed.
        """
        d = self.dir_for(stage, key)
        try:
            data = (d / MANIFEST).read_bytes()
        except (FileNotFoundError, NotADirectoryError):
            return None
        except OSError as exc:
            self._damaged(d / MANIFEST, f"unreadable ({exc.strerror or exc})")
            return None
        try:
            m = Manifest.from_json(data)
        except ValueError as exc:
            self._damaged(d / MANIFEST, str(exc))
            return None
        if m.key != key:
            self._damaged(d / MANIFEST, f"records key {m.key}, not {key}")
            return None
        if not verify:
            return m
        for t in m.tables:
            name = f"{t}.parquet"
            rec = m.files.get(name)
            problem = (
                "no integrity record in the manifest"
                if not isinstance(rec, dict)
                else check_file(d / name, rec, memo=self._verified())
            )
            if problem is not None:
                self._damaged(d / name, problem)
                return None
        if self._verified_memo is not None and not self.readonly:
            self._verified_memo.save()
        return m

    def _damaged(self, path: Path, problem: str) -> None:
        msg = f"cached artefact {path} is damaged ({problem}): recomputing it"
        self.damaged.append(msg)
        if str(path) not in _WARNED:
            _WARNED.add(str(path))
            log.warning("%s", msg)

    def put(
        self,
        stage: str,
        key: str,
        tables: dict[str, pd.DataFrame],
        status: str,
        elapsed_s: float,
        notes: dict[str, Any],
        identity: dict[str, Any],
        units: dict[str, dict[str, str]] | None = None,
        replace: bool = False,
    ) -> Manifest:
        """Write tables then the manifest into a temp dir, then rename it into place.

        With ``replace`` (``run --force``) a complete artefact already in place gives way
        to the new one unless their tables are identical (then the old one stays, with its
        publication records).

        Returns the manifest of whichever copy ended up in place.
        """
        final = self.dir_for(stage, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:12]}-", dir=final.parent))
        try:
            os.chmod(tmp, 0o755)  # mkdtemp creates 0700; workers of other users read it
            files = {}
            for name, df in tables.items():
                write_table(
                    tmp / f"{name}.parquet",
                    df,
                    units=(units or {}).get(name),
                    metadata={"pfsurvey_stage": stage, "pfsurvey_key": key},
                )
                files[f"{name}.parquet"] = file_record(tmp / f"{name}.parquet")
            manifest = Manifest(
                stage=stage,
                key=key,
                status=status,
                tables=tuple(tables),
                created=time.time(),
                elapsed_s=elapsed_s,
                notes=notes,
                identity=identity,
                files=files,
            )
            self._write_manifest(tmp, manifest)
            try:
                os.rename(tmp, final)
            except OSError:
                # Another run put the same key in place first (or a stale partial dir is
                # there). A complete copy wins; a partial one is replaced.
                old = self.lookup(stage, key)
                if old is not None and (not replace or same_tables(old, manifest)):
                    shutil.rmtree(tmp, ignore_errors=True)
                else:
                    stale = final.with_name(f".stale-{uuid.uuid4().hex[:8]}-{key[:12]}")
                    try:
                        os.rename(final, stale)
                        shutil.rmtree(stale, ignore_errors=True)
                    except FileNotFoundError:
                        pass
                    try:
                        os.rename(tmp, final)
                    except OSError:
                        shutil.rmtree(tmp, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        found = self.lookup(stage, key)
        if found is None:
            raise RuntimeError(f"artefact {stage}/{key} vanished after write")
        return found

    @staticmethod
    def _write_manifest(directory: Path, manifest: Manifest) -> None:
        atomic_write_bytes(directory / MANIFEST, manifest.to_json())

    def clean_temp(self, older_than_s: float = 3600.0) -> int:
        """Remove temp/stale dirs left by killed runs (older than ``older_than_s``): real
        folders of ``cache/<stage>/<xx>/`` only, never through a link."""
        n = 0
        now = time.time()
        for d in _shard_temps(self.cache):
            try:
                if now - os.lstat(d).st_mtime > older_than_s and not os.path.islink(d):
                    shutil.rmtree(d, ignore_errors=True)
                    n += 1
            except FileNotFoundError:
                pass
        return n


def _real_subdirs(d: Path) -> list[Path]:
    try:
        return [Path(e.path) for e in os.scandir(d) if e.is_dir(follow_symlinks=False)]
    except (FileNotFoundError, NotADirectoryError):
        return []


def _shard_temps(cache: Path) -> list[Path]:
    """The ``.*-*`` folders of ``cache/<stage>/<xx>/``, reached without following a link."""
    if os.path.islink(cache):
        return []
    return [
        t
        for stage in _real_subdirs(cache)
        for shard in _real_subdirs(stage)
        for t in _real_subdirs(shard)
        if t.name.startswith(".") and "-" in t.name
    ]
