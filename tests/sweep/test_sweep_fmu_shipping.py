"""The FMU reaches workers as bytes when they cannot see the client's file."""

from __future__ import annotations

import hashlib

import pytest

from controller.sweep import task


def test_worker_without_the_client_file_gets_a_copy_with_the_same_bytes(tmp_path, monkeypatch, fmu2_path):
    monkeypatch.setattr(task, "FMU_CACHE", tmp_path / "cache")
    content = fmu2_path.read_bytes()
    sha = hashlib.sha256(content).hexdigest()
    path = task.fmu_on_this_host(content, sha, str(tmp_path / "not-on-this-host.fmu"))
    assert path == tmp_path / "cache" / f"{sha}.fmu"
    assert path.read_bytes() == content
    assert task.fmu_on_this_host(b"", sha, None) == path  # the second task finds it cached


def test_worker_that_sees_the_client_file_uses_it(tmp_path, monkeypatch, fmu2_path):
    monkeypatch.setattr(task, "FMU_CACHE", tmp_path / "cache")
    content = fmu2_path.read_bytes()
    sha = hashlib.sha256(content).hexdigest()
    assert task.fmu_on_this_host(content, sha, str(fmu2_path)) == fmu2_path
    assert not (tmp_path / "cache").exists()


def test_bytes_that_do_not_match_their_hash_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(task, "FMU_CACHE", tmp_path / "cache")
    with pytest.raises(ValueError):
        task.fmu_on_this_host(b"not an fmu", hashlib.sha256(b"another").hexdigest(), None)
    assert not list((tmp_path / "cache").glob("*.fmu"))
