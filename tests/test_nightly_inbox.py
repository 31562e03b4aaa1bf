"""Issue 24 items 4-6: nightly handles each inbox entry on its own, absorbs in an order a
crash at any point loses nothing by, and never follows a link out of the inbox."""

from __future__ import annotations

import json
import os
import shutil

import pytest
from bldfixtures import make_walk

import pfsurvey.nightly as nightly
from pfsurvey.io.building import read_building, walk_dir
from pfsurvey.nightly import absorb_inbox, run_nightly


def _deliver(inbox, walk, floor="F1", seed=3):
    """A walk of the building format dropped into ``inbox`` as ``inbox/<walk>``."""
    tmp = inbox.parent / f"deliver-{walk}"
    make_walk(tmp, walk, floor, seed=seed)
    inbox.mkdir(exist_ok=True)
    os.rename(walk_dir(tmp, walk), inbox / walk)
    shutil.rmtree(tmp)
    return inbox / walk


def _files(d):
    return {
        p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()
    }


def _rejected(inbox, name):
    return next(inbox.glob(f".rejected/*/{name}"))


def test_one_bad_walk_does_not_block_the_inbox(tiny_building, tmp_path):
    inbox = tmp_path / "inbox"
    _deliver(inbox, "a1")
    bad = _deliver(inbox, "b2", seed=4)
    text = (bad / "walk.toml").read_text()
    (bad / "walk.toml").write_text(
        'start_heading_rad = "north"\n' + text.replace("start_heading_rad = 0.0\n", "")
    )
    _deliver(inbox, "c3", seed=5)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == ["a1", "c3"] and rep.error is None
    assert [w for w, _ in rep.rejected] == ["b2"]
    why = (_rejected(inbox, "b2") / "REJECTED.txt").read_text()
    assert "walk.toml" in why and "start_heading_rad must be a number" in why
    walks = dict(read_building(tiny_building).walks)
    assert walks.get("a1") == "F1" and walks.get("c3") == "F1" and "b2" not in walks
    assert sorted(p.name for p in inbox.iterdir() if not p.name.startswith(".")) == []


def test_nightly_with_a_bad_walk_writes_nightly_json(tiny_building, tmp_path):
    inbox, art = tmp_path / "inbox", tmp_path / "art"
    bad = _deliver(inbox, "b2", seed=4)
    (bad / "walk.toml").write_text((bad / "walk.toml").read_text().replace("0.0", '"north"', 1))
    man = tmp_path / "nightly.toml"
    man.write_text(
        f'art = "{art}"\nscheduler = "sync"\n[[building]]\nbdir = "{tiny_building}"\n'
        f'inbox = "{inbox}"\n'
    )
    doc = run_nightly(man, None)
    assert [w for w, _ in doc["inbox"][0]["rejected"]] == ["b2"]
    written = json.loads((art / "nightly.json").read_text())
    assert [w for w, _ in written["inbox"][0]["rejected"]] == ["b2"]


def test_a_reader_bug_rejects_the_entry_not_the_night(tiny_building, tmp_path, monkeypatch):
    inbox = tmp_path / "inbox"
    _deliver(inbox, "a1")
    _deliver(inbox, "b2", seed=4)
    real = nightly.read_walk_toml

    def buggy(path):
        if path.parent.name == "b2":
            raise ValueError("could not convert string to float: 'north'")
        return real(path)

    monkeypatch.setattr(nightly, "read_walk_toml", buggy)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == ["a1"]
    assert rep.rejected[0][0] == "b2" and "ValueError" in rep.rejected[0][1]
    assert "b2" in rep.rejected[0][1]


# ------------------------------------------------------------------ crash at each step

STEPS = ["copy_tree_nofollow", "replace_dir", "record_walk", "move_done"]


@pytest.mark.parametrize("step", STEPS)
def test_a_crash_at_any_step_loses_nothing(tiny_building, tmp_path, monkeypatch, step):
    inbox = tmp_path / "inbox"
    entry = _deliver(inbox, "a1")
    want = _files(entry)
    real = getattr(nightly, step)

    def crash(*args, **kwargs):
        if step == "copy_tree_nofollow":  # half a copy, then the crash
            os.mkdir(args[1])
            (args[1] / "walk.toml").write_bytes(b"partial")
        raise RuntimeError(f"crash in {step}")

    monkeypatch.setattr(nightly, step, crash)
    with pytest.raises(RuntimeError, match="crash"):
        absorb_inbox(tiny_building, inbox, "S1")
    assert _files(entry) == want  # still in the inbox, whole
    monkeypatch.setattr(nightly, step, real)
    rep = absorb_inbox(tiny_building, inbox, "S2")
    assert rep.added + rep.replaced == ["a1"] and not rep.rejected and rep.error is None
    assert dict(read_building(tiny_building).walks)["a1"] == "F1"
    assert _files(walk_dir(tiny_building, "a1")) == want
    assert not entry.exists() and _files(next(inbox.glob(".done/*/a1"))) == want
    assert not [p for p in (tiny_building / "walks").iterdir() if p.name.startswith(".")]


def test_a_read_only_building_keeps_the_walk_in_the_inbox(tiny_building, tmp_path, monkeypatch):
    inbox = tmp_path / "inbox"
    entry = _deliver(inbox, "a1")

    def read_only(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tiny_building / "building.toml"))

    monkeypatch.setattr(nightly, "record_walk", read_only)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == [] and not rep.rejected
    assert "cannot absorb a1" in rep.error and "Permission denied" in rep.error
    assert entry.is_dir()
    monkeypatch.undo()
    assert absorb_inbox(tiny_building, inbox, "S2").added == ["a1"]


def test_record_walk_keeps_keys_it_does_not_own(tiny_building):
    path = tiny_building / "building.toml"
    path.write_text(path.read_text() + "\n[georef.F1]\norigin_lat = 52.5\norigin_lon = 4.25\n")
    nightly.record_walk(tiny_building, "w9", "F1")
    assert "[georef.F1]\norigin_lat = 52.5" in path.read_text()
    assert ("w9", "F1") in read_building(tiny_building).walks


# ------------------------------------------------------------------ links


def test_a_link_inside_a_walk_is_refused(tiny_building, tmp_path):
    inbox = tmp_path / "inbox"
    outside = tmp_path / "secret.txt"
    outside.write_text("root:x:0:0\n")
    entry = _deliver(inbox, "a1")
    (entry / "truth.parquet").unlink()
    (entry / "truth.parquet").symlink_to(outside)
    sub = _deliver(inbox, "b2", seed=4)
    (sub / "extra").symlink_to(tmp_path, target_is_directory=True)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == []
    why = dict(rep.rejected)
    assert "truth.parquet: is a symbolic link" in why["a1"]
    assert "extra: is a symbolic link" in why["b2"]
    assert not walk_dir(tiny_building, "a1").exists()
    assert outside.read_text() == "root:x:0:0\n"
    assert not any(b"root:x" in p.read_bytes() for p in tiny_building.rglob("*") if p.is_file())


def test_an_entry_that_is_a_link_is_refused_and_its_target_untouched(tiny_building, tmp_path):
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    elsewhere = _deliver(tmp_path / "elsewhere", "a1")  # a valid walk, outside the inbox
    before = _files(elsewhere)
    (inbox / "a1").symlink_to(elsewhere, target_is_directory=True)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == [] and "is a symbolic link" in dict(rep.rejected)["a1"]
    moved = _rejected(inbox, "a1")
    assert moved.is_symlink()  # the link moved, not its target
    assert (moved.parent / "a1.REJECTED.txt").exists()
    assert _files(elsewhere) == before  # nothing written into the outside folder
    assert not walk_dir(tiny_building, "a1").exists()


def test_special_files_and_plain_files_are_refused(tiny_building, tmp_path):
    inbox = tmp_path / "inbox"
    entry = _deliver(inbox, "a1")
    os.mkfifo(entry / "pipe")
    (inbox / "notes.txt").write_text("hi")
    rep = absorb_inbox(tiny_building, inbox, "S1")
    why = dict(rep.rejected)
    assert "pipe: not a regular file" in why["a1"]
    assert "not a walk folder" in why["notes.txt"]


def test_a_link_that_appears_after_the_check_is_not_followed(tiny_building, tmp_path, monkeypatch):
    inbox = tmp_path / "inbox"
    outside = tmp_path / "secret.txt"
    outside.write_text("secret")
    entry = _deliver(inbox, "a1")
    real = nightly.check_entry

    def check_then_swap(e, meta):
        wm = real(e, meta)
        (e / "truth.parquet").unlink()
        (e / "truth.parquet").symlink_to(outside)
        return wm

    monkeypatch.setattr(nightly, "check_entry", check_then_swap)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == [] and "truth.parquet" in dict(rep.rejected)["a1"]
    assert not walk_dir(tiny_building, "a1").exists()
    assert not [p for p in (tiny_building / "walks").iterdir() if p.name.startswith(".")]
    assert not entry.exists()


@pytest.mark.parametrize("planted", [".rejected", ".done", ".rejected/S1"])
def test_a_planted_done_or_rejected_link_is_not_followed(tiny_building, tmp_path, planted):
    inbox = tmp_path / "inbox"
    _deliver(inbox, "a1")
    bad = _deliver(inbox, "b2", seed=4)
    (bad / "walk.toml").write_text("id = 3\n")
    outside = tmp_path / "outside"
    outside.mkdir()
    (inbox / planted).parent.mkdir(parents=True, exist_ok=True)
    (inbox / planted).symlink_to(outside, target_is_directory=True)
    rep = absorb_inbox(tiny_building, inbox, "S1")
    assert rep.added == [] and rep.rejected == []
    assert "not a folder (a link?)" in rep.error and planted.split("/")[0] in rep.error
    assert list(outside.iterdir()) == []
    assert (inbox / "a1").is_dir() and (inbox / "b2").is_dir()  # left for a fixed inbox
