"""Where the real sequences are looked for: explicit path > $SHARED_DATA > ../shared/data."""

from __future__ import annotations

from pathlib import Path

import hmtt
from hmtt.datasets import shared_data_dir
from hmtt.datasets.shared_data import absent_reason, package_root


def test_explicit_path_wins_over_the_environment_and_the_root(monkeypatch, tmp_path):
    monkeypatch.setenv("SHARED_DATA", "/env/data")
    assert shared_data_dir(tmp_path / "given", root=tmp_path / "proj") == tmp_path / "given"
    assert shared_data_dir("rel/data") == Path("rel/data")  # returned as given


def test_environment_variable_wins_over_the_default(monkeypatch, tmp_path):
    monkeypatch.setenv("SHARED_DATA", "/env/data")
    assert shared_data_dir(root=tmp_path / "proj") == Path("/env/data")
    assert shared_data_dir() == Path("/env/data")


def test_default_is_shared_data_beside_the_root(monkeypatch, tmp_path):
    monkeypatch.delenv("SHARED_DATA", raising=False)
    assert shared_data_dir(root=tmp_path / "proj") == tmp_path / "shared" / "data"
    monkeypatch.setenv("SHARED_DATA", "")  # empty counts as unset
    assert shared_data_dir(root=tmp_path / "proj") == tmp_path / "shared" / "data"


def test_default_root_is_the_folder_holding_the_package(monkeypatch):
    monkeypatch.delenv("SHARED_DATA", raising=False)
    root = Path(hmtt.__file__).resolve().parents[1]
    assert package_root() == root
    assert shared_data_dir() == root.parent / "shared" / "data"


def test_absence_reason_names_the_path_and_the_ways_to_set_it():
    msg = absent_reason(Path("/nowhere/tud_campus"))
    assert msg.startswith("/nowhere/tud_campus is absent")
    assert "--shared-data DIR" in msg and "SHARED_DATA" in msg and "../shared/data" in msg
    assert "--shared-data" not in absent_reason("/x", option=None)
