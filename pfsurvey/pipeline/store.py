"""Content-addressed artefact store with atomic, manifest-last writes.

Layout under the artefact root ``<art>``::

    <art>/cache/<stage>/<key[:2]>/<key>/<table>.parquet
    <art>/cache/<stage>/<key[:2]>/<key>/manifest.json     written last

An artefact directory is assembled in a private temp directory beside its final place;
the manifest is written into it last and the directory is then renamed into place in one
``os.rename``. A directory without a manifest (a crash, or a foreign copy) is treated as
absent, so a reader never sees a partial artefact. When two runs produce the same key at
once, the first rename wins and the other discards its copy: same key, same content.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import pandas as pd

from pfsurvey.io.building import atomic_write_bytes, write_table

__all__ = ["ArtefactStore", "Manifest", "hash_file", "hash_files", "MANIFEST"]

MANIFEST = "manifest.json"


def hash_file(path: str | Path) -> str:
    """BLAKE2b-128 of a file's bytes."""
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class _StatHashCache:
    """Per-process memo of file hashes keyed by (path, size, mtime_ns, inode).

    Persisted to ``<art>/cache/filehashes.json`` so a no-op rerun does not re-read every
    raw input; the file is rewritten atomically and a lost update only costs a re-hash.
    """

    def __init__(self, path: Path):
        self.path = path
        self.lock = threading.Lock()
        try:
            self.data: dict[str, Any] = json.loads(path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            self.data = {}
        self.dirty = False

    def get(self, f: Path) -> str:
        st = f.stat()
        sig = [st.st_size, st.st_mtime_ns, st.st_ino]
        k = str(f.resolve())
        with self.lock:
            hit = self.data.get(k)
            if hit and hit[0] == sig:
                return hit[1]
        digest = hash_file(f)
        with self.lock:
            self.data[k] = [sig, digest]
            self.dirty = True
        return digest

    def save(self) -> None:
        with self.lock:
            if not self.dirty:
                return
            atomic_write_bytes(self.path, json.dumps(self.data).encode())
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

    def to_json(self) -> bytes:
        return json.dumps({"stage": self.stage, "key": self.key, "status": self.status,
                           "tables": list(self.tables), "created": self.created,
                           "elapsed_s": self.elapsed_s, "notes": self.notes,
                           "identity": self.identity}, indent=1, default=str).encode()

    @classmethod
    def from_json(cls, data: bytes) -> "Manifest":
        d = json.loads(data)
        return cls(stage=d["stage"], key=d["key"], status=d["status"],
                   tables=tuple(d["tables"]), created=d["created"], elapsed_s=d["elapsed_s"],
                   notes=d.get("notes", {}), identity=d.get("identity", {}))


class ArtefactStore:
    """The cache under ``<art>/cache``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.cache = self.root / "cache"
        self.cache.mkdir(parents=True, exist_ok=True)
        self._hashes: _StatHashCache | None = None  # loaded on first use: only planning hashes

    def _hash_cache(self) -> _StatHashCache:
        if self._hashes is None:
            self._hashes = _StatHashCache(self.cache / "filehashes.json")
        return self._hashes

    def hash_inputs(self, paths: Iterable[Path]) -> str:
        return hash_files(paths, hasher=self._hash_cache().get)

    def save_hashes(self) -> None:
        if self._hashes is not None:
            self._hashes.save()

    def dir_for(self, stage: str, key: str) -> Path:
        return self.cache / stage / key[:2] / key

    def lookup(self, stage: str, key: str) -> Manifest | None:
        """The manifest of a complete artefact, or None (absent, partial or unreadable)."""
        try:
            data = (self.dir_for(stage, key) / MANIFEST).read_bytes()
            m = Manifest.from_json(data)
        except (FileNotFoundError, NotADirectoryError, json.JSONDecodeError, KeyError):
            return None
        return m if m.key == key else None

    def put(self, stage: str, key: str, tables: dict[str, pd.DataFrame], status: str,
            elapsed_s: float, notes: dict[str, Any], identity: dict[str, Any],
            units: dict[str, dict[str, str]] | None = None) -> Manifest:
        """Write tables then the manifest into a temp dir, then rename it into place.

        Returns the manifest of whichever copy ended up in place.
        """
        final = self.dir_for(stage, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:12]}-", dir=final.parent))
        try:
            os.chmod(tmp, 0o755)  # mkdtemp creates 0700; workers of other users read it
            for name, df in tables.items():
                write_table(tmp / f"{name}.parquet", df, units=(units or {}).get(name),
                            metadata={"pfsurvey_stage": stage, "pfsurvey_key": key})
            manifest = Manifest(stage=stage, key=key, status=status, tables=tuple(tables),
                                created=time.time(), elapsed_s=elapsed_s, notes=notes,
                                identity=identity)
            self._write_manifest(tmp, manifest)
            try:
                os.rename(tmp, final)
            except OSError:
                # Another run put the same key in place first (or a stale partial dir is
                # there). A complete copy wins; a partial one is replaced.
                if self.lookup(stage, key) is not None:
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
        """Remove temp/stale dirs left by killed runs (older than ``older_than_s``)."""
        n = 0
        now = time.time()
        for d in self.cache.glob("*/*/.*-*"):
            try:
                if d.is_dir() and now - d.stat().st_mtime > older_than_s:
                    shutil.rmtree(d, ignore_errors=True)
                    n += 1
            except FileNotFoundError:
                pass
        return n
