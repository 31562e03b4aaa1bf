"""Issue 24 item 7: the raw-input hash memo trusts a file only while its size, mtime,
ctime, inode and device are unchanged, so an in-place edit that restores size and mtime is
still seen."""

from __future__ import annotations

import os
import time

import pandas as pd

from pfsurvey.io.building import walk_dir
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.store import ArtefactStore


def _edit_keeping_size_and_mtime(path, old: bytes, new: bytes) -> None:
    assert len(old) == len(new)
    st = path.stat()
    time.sleep(0.05)  # ctime has the kernel's coarse clock: let it tick
    data = path.read_bytes()
    assert old in data
    with open(path, "r+b") as fh:  # in place: same inode
        fh.write(data.replace(old, new))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    after = path.stat()
    assert (after.st_size, after.st_mtime_ns, after.st_ino) == (
        st.st_size,
        st.st_mtime_ns,
        st.st_ino,
    )


def test_memo_sees_an_edit_that_keeps_size_and_mtime(tmp_path):
    f = tmp_path / "walk.toml"
    f.write_bytes(b"start_x_m = 1.0\n")
    store = ArtefactStore(tmp_path / "art")
    before = store.hash_inputs([f])
    store.save_hashes()
    _edit_keeping_size_and_mtime(f, b"1.0", b"2.0")
    assert ArtefactStore(tmp_path / "art").hash_inputs([f]) != before  # from the saved memo
    assert store.hash_inputs([f]) != before  # from the in-process memo


def test_rerun_after_same_size_and_mtime_edit_uses_the_new_start(tiny_building, tmp_path):
    art = tmp_path / "art"
    assert run_pipeline([tiny_building], art, scheduler="sync", stages=["ingest"]).ok
    wt = walk_dir(tiny_building, "w1") / "walk.toml"
    _edit_keeping_size_and_mtime(wt, b"start_x_m = 1.0", b"start_x_m = 2.0")
    res = run_pipeline([tiny_building], art, scheduler="sync", stages=["ingest"])
    by = {r["walk"]: r["status"] for r in res.records if r["stage"] == "ingest"}
    assert by == {"w1": "ok", "w2": "cached"}
    rec = next(r for r in res.records if r["stage"] == "ingest" and r["walk"] == "w1")
    d = ArtefactStore(art).dir_for("ingest", rec["key"])
    meta = pd.read_parquet(d / "meta.parquet")
    assert meta["start_x_m"].iloc[0] == 2.0
