"""Which files designer wrote (designer.report.ownership): the marker's records, checked against an
independent hash, and what never counts as designer's (links, folders, changed files, FIFOs)."""

from __future__ import annotations

import hashlib
import json
import os

import pytest

from designer.report.ownership import (
    FILE_NAMES, MARKER, NOTE, TEMP_MARKER, Record, is_designers, is_results_folder, mark_temporary, marker_text,
    record, recorded, temp_owner,
)


def test_a_record_is_the_size_and_sha256_of_a_regular_file(tmp_path):
    data = os.urandom(3 << 20)  # more than one read block
    (tmp_path / "a.bin").write_bytes(data)
    assert record(tmp_path / "a.bin") == Record(len(data), hashlib.sha256(data).hexdigest())
    (tmp_path / "link").symlink_to(tmp_path / "a.bin")
    os.mkfifo(tmp_path / "fifo")  # opened without blocking, refused
    (tmp_path / "dir").mkdir()
    assert [record(tmp_path / n) for n in ("link", "fifo", "dir", "missing")] == [None] * 4


def test_the_marker_round_trips_its_records(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    rec = record(tmp_path / "summary.json")
    (tmp_path / MARKER).write_text(marker_text({"summary.json": rec}))
    assert (tmp_path / MARKER).read_text().startswith(NOTE + "\n")
    assert is_results_folder(tmp_path) and recorded(tmp_path) == {"summary.json": rec}
    assert is_designers(tmp_path, "summary.json", recorded(tmp_path))
    (tmp_path / "summary.json").write_text("{ }")  # changed by the user: no longer designer's
    assert not is_designers(tmp_path, "summary.json", recorded(tmp_path))
    assert not is_designers(tmp_path, "other.txt", recorded(tmp_path))


def test_a_file_replaced_by_a_link_or_a_folder_is_not_designers(tmp_path):
    (tmp_path / "x").write_text("x")
    records = {"x": record(tmp_path / "x"), "y": record(tmp_path / "x")}
    (tmp_path / "y").symlink_to(tmp_path / "x")  # a link to identical content
    assert is_designers(tmp_path, "x", records) and not is_designers(tmp_path, "y", records)
    (tmp_path / "x").unlink()
    (tmp_path / "x").mkdir()
    assert not is_designers(tmp_path, "x", records)


@pytest.mark.parametrize("text", ["", "garbage", NOTE + "\n{not json", NOTE + '\n{"files": [1]}', "\udcff"])
def test_an_unreadable_marker_records_nothing(tmp_path, text):
    (tmp_path / MARKER).write_bytes(text.encode("utf-8", "surrogateescape"))
    (tmp_path / "summary.json").write_text("{}")
    assert is_results_folder(tmp_path) and recorded(tmp_path) == {}


def test_a_marker_entry_with_a_path_is_ignored(tmp_path):
    (tmp_path / MARKER).write_text(NOTE + "\n" + json.dumps({"files": {"../x": {"size": 1, "sha256": "0"}}}))
    assert recorded(tmp_path) == {}


def test_an_old_marker_records_designers_names_as_they_are(tmp_path):
    (tmp_path / MARKER).write_text("This folder was written by designer; it replaces only folders holding this file.\n")
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "report.html").mkdir()
    assert "summary.json" in FILE_NAMES and "report.html" in FILE_NAMES
    assert recorded(tmp_path) == {"summary.json": record(tmp_path / "summary.json")}


def test_a_marker_that_is_a_folder_or_link_does_not_mark(tmp_path):
    (tmp_path / MARKER).mkdir()
    assert not is_results_folder(tmp_path) and recorded(tmp_path) == {}
    other = tmp_path / "other"
    other.mkdir()
    (other / MARKER).symlink_to(tmp_path / "nowhere")
    assert not is_results_folder(other)
    (tmp_path / "linked").symlink_to(other)
    assert not is_results_folder(tmp_path / "linked")



def test_a_link_to_a_results_folder_is_not_one(tmp_path):
    # Issue 27: designer writes into the folder it marked, never through a link to it.
    real = tmp_path / "real"
    real.mkdir()
    (real / "summary.json").write_text("{}")
    (real / MARKER).write_text(marker_text({"summary.json": record(real / "summary.json")}))
    (tmp_path / "link").symlink_to(real)
    assert is_results_folder(real) and recorded(real)
    assert not is_results_folder(tmp_path / "link") and recorded(tmp_path / "link") == {}

def test_the_temporary_marker_names_this_process(tmp_path):
    assert temp_owner(tmp_path) is None
    mark_temporary(tmp_path)
    assert temp_owner(tmp_path) == os.getpid()
    for text in ("pid x", "", "12"):
        (tmp_path / TEMP_MARKER).write_text(text)
        assert temp_owner(tmp_path) is None
    assert temp_owner(tmp_path / "missing") is None
