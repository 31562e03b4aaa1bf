"""Nightly workflow: inbox absorbed, only what changed recomputed, bad walks rejected alone."""

from __future__ import annotations

import json

from bldfixtures import make_walk

from pfsurvey.io.building import read_building
from pfsurvey.nightly import read_manifest, run_nightly


def test_nightly_absorbs_inbox_and_recomputes_only_new_work(tiny_building, tmp_path):
    art, inbox = tmp_path / "art", tmp_path / "inbox"
    man = tmp_path / "nightly.toml"
    man.write_text(
        f'art = "{art}"\nscheduler = "sync"\n\n[[building]]\nbdir = "{tiny_building}"\n'
        f'inbox = "{inbox}"\n'
    )
    first = run_nightly(man)
    assert first["failed"] == [] and first["counts"].get("failed", 0) == 0
    # the survey app drops one new walk and one broken walk into the inbox
    make_walk(inbox.parent / "inbox_tmp", "w3", "F1", seed=3)
    (inbox).mkdir()
    (inbox.parent / "inbox_tmp" / "walks" / "w3").rename(inbox / "w3")
    make_walk(inbox.parent / "inbox_tmp", "w4", "F9", seed=4)  # unknown floor
    (inbox.parent / "inbox_tmp" / "walks" / "w4").rename(inbox / "w4")
    doc = run_nightly(man)
    assert doc["inbox"][0]["added"] == ["w3"]
    assert [w for w, _ in doc["inbox"][0]["rejected"]] == ["w4"]
    assert "unknown floor" in (next(inbox.glob(".rejected/*/w4")) / "REJECTED.txt").read_text()
    assert ("w3", "F1") in read_building(tiny_building).walks
    run = json.loads((art / "run.json").read_text())
    by = {(t["stage"], t["walk"]): t["status"] for t in run["tasks"] if t["walk"]}
    assert by[("ingest", "w3")] == "ok" and by[("ingest", "w1")] == "cached"
    assert all(s == "cached" for (st, w), s in by.items() if w in ("w1", "w2"))
    assert not any(p.name == "w3" for p in inbox.iterdir())  # moved to .done
    assert (art / "nightly.json").exists()


def test_manifest_errors(tmp_path):
    import pytest

    from pfsurvey.errors import InputError

    m = tmp_path / "m.toml"
    m.write_text('art = "a"\n[[building]]\nbdir = "b"\nbogus = 1\n')
    with pytest.raises(InputError, match="m.toml"):
        read_manifest(m)


def test_manifest_types_are_checked(tmp_path):
    import pytest

    from pfsurvey.errors import InputError

    m = tmp_path / "m.toml"
    for body, match in [
        ('art = 3\n[[building]]\nbdir = "b"\n', "art must be a non-empty string"),
        ('art = "a"\n[[building]]\nbdir = true\n', r"building\[0\]\.bdir must be"),
        ('art = "a"\nworkers = true\n[[building]]\nbdir = "b"\n', "workers must be a positive"),
        ('art = "a"\nbuilding = [1]\n', "building must be an array of tables"),
    ]:
        m.write_text(body)
        with pytest.raises(InputError, match=match):
            read_manifest(m)
    m.write_text('art = "a"\nworkers = 2\n[[building]]\nbdir = "b"\ninbox = "i"\n')
    man = read_manifest(m)
    assert man.workers == 2 and man.buildings == ((tmp_path / "b", tmp_path / "i"),)
