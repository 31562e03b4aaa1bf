"""The first run says it is compiling: `kernels_cold` tells a cold numba cache from a warm one."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from pfsurvey.pipeline.warm import KERNEL_PACKAGES, kernels_cold


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "pfsurvey"
    for sub in KERNEL_PACKAGES:
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "kernels.py").write_text("import numba\n")
    return pkg


def _index(cache: Path, pkg: Path, sub: str, mtime: float) -> None:
    src = (pkg / sub).resolve()
    d = cache / f"{src.name}_{hashlib.sha1(str(src).encode()).hexdigest()}"
    d.mkdir(parents=True, exist_ok=True)
    nbi = d / "kernels.f-1.py311.nbi"
    nbi.write_bytes(b"")
    os.utime(nbi, (mtime, mtime))


def test_an_empty_cache_is_cold_and_fresh_indexes_are_warm(tmp_path):
    pkg, cache = _package(tmp_path), tmp_path / "cache"
    assert kernels_cold(cache, pkg)
    now = (pkg / KERNEL_PACKAGES[0] / "kernels.py").stat().st_mtime
    _index(cache, pkg, KERNEL_PACKAGES[0], now + 10)
    assert kernels_cold(cache, pkg)  # one package still cold
    for sub in KERNEL_PACKAGES:
        _index(cache, pkg, sub, now + 10)
    assert not kernels_cold(cache, pkg)


def test_an_index_older_than_its_source_is_cold(tmp_path):
    pkg, cache = _package(tmp_path), tmp_path / "cache"
    now = (pkg / KERNEL_PACKAGES[0] / "kernels.py").stat().st_mtime
    for sub in KERNEL_PACKAGES:
        _index(cache, pkg, sub, now - 100)  # the source was edited after the kernels cached
    assert kernels_cold(cache, pkg)


def test_by_default_it_reads_numba_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "none"))
    assert kernels_cold()  # nothing cached there
