"""A no-op rerun does only what deciding "nothing to do" needs (issue 14: <= 1.5 s for 100
walks): no worker server started, no cached table read to re-publish an unchanged one."""

from __future__ import annotations

from pfsurvey.config import load_config
from pfsurvey.pipeline import graph, publish
from pfsurvey.pipeline.graph import run_pipeline

SMALL = ["pf1.n_min=50", "pf1.n_max=100", "pf2.n_min=50", "pf2.n_max=100"]


def test_noop_rerun_starts_no_worker_server_and_reads_no_table(
    tiny_building, tmp_path, monkeypatch
):
    cfg = load_config(sets=SMALL)
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, cfg, scheduler="sync")
    assert res.ok and (art / "fingerprints" / "maps").exists()

    def no_server(method):
        raise AssertionError("a no-op rerun started the worker server")

    reads = []
    real_read = publish.read_table
    monkeypatch.setattr(graph, "start_worker_server", no_server)
    monkeypatch.setattr(publish, "read_table", lambda p: reads.append(p) or real_read(p))
    res = run_pipeline([tiny_building], art, cfg, scheduler="distributed")
    assert set(res.counts) == {"cached"}
    assert reads == []
    assert "cluster_start_s" not in res.phases

    # a damaged published database is still re-published from the cache (reading it)
    link = art / "fingerprints" / "maps" / "building=tiny"
    part = next(link.resolve().rglob("*.parquet"))
    part.write_bytes(part.read_bytes()[:-10])
    res = run_pipeline([tiny_building], art, cfg, scheduler="sync")
    assert set(res.counts) == {"cached"} and reads
    assert (
        next((art / "fingerprints" / "maps" / "building=tiny").resolve().rglob("*.parquet"))
        .stat()
        .st_size
        > 0
    )
