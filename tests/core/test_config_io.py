"""Config TOML round-trip and rejection; atomic writes leave no partial file."""

import dataclasses
import os

import pytest

from hmtt._io import atomic_open, atomic_write_all, atomic_write_text, sha256_file
from hmtt.config import config_from_dict, config_to_dict, dumps_toml, load_config, save_config
from hmtt.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class Inner:
    rate: float = 0.5  # a rate
    names: tuple[str, ...] = ("a", "b")  # names


@dataclasses.dataclass(frozen=True)
class Outer:
    n: int = 3  # a count
    flag: bool = False  # a switch
    limit: float | None = None  # optional
    inner: Inner = dataclasses.field(default_factory=Inner)  # nested

    def __post_init__(self):
        if self.n < 0:
            raise ValueError(f"n must be >= 0. Got {self.n}.")


def test_round_trip(tmp_path):
    cfg = Outer(n=5, flag=True, limit=2.5, inner=Inner(rate=0.25, names=("x",)))
    path = tmp_path / "c.toml"
    save_config(cfg, path)
    assert load_config(Outer, path) == cfg
    assert config_from_dict(Outer, config_to_dict(Outer())) == Outer()
    assert "[inner]" in dumps_toml(config_to_dict(cfg))


def test_rejections(tmp_path):
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict(Outer, {"m": 1})
    with pytest.raises(ConfigError, match="inner.rate: expected a number"):
        config_from_dict(Outer, {"inner": {"rate": "fast"}})
    with pytest.raises(ConfigError, match="expected an integer"):
        config_from_dict(Outer, {"n": True})
    with pytest.raises(ConfigError, match="Got -1"):
        config_from_dict(Outer, {"n": -1})
    for text in ("inf", "-inf", "nan"):  # TOML has them; no parameter means anything there
        p = tmp_path / f"{text}.toml"
        p.write_text(f"[inner]\nrate = {text}\n", encoding="utf-8")
        with pytest.raises(ConfigError, match="inner.rate: expected a finite number"):
            load_config(Outer, p)
    bad = tmp_path / "bad.toml"
    bad.write_text("n = [", encoding="utf-8")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_config(Outer, bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_config(Outer, tmp_path / "missing.toml")


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    p = tmp_path / "f.txt"
    atomic_write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic_open(p, "w", encoding="utf-8") as fh:
            fh.write("new partial")
            raise RuntimeError("killed")
    assert p.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["f.txt"]
    import hashlib
    assert sha256_file(p) == hashlib.sha256(b"old").hexdigest()


def test_atomic_write_to_a_folder_names_it_and_writes_nothing(tmp_path):
    # it failed in os.replace after the whole write: "[Errno 21] Is a directory:
    # '.../.out.xml.k2j3.tmp' -> 'out.xml'", naming the temporary file
    folder = tmp_path / "out.xml"
    folder.mkdir()
    written = []
    with pytest.raises(IsADirectoryError, match=f"cannot write {folder}: it is a folder"):
        with atomic_open(folder, "w", encoding="utf-8") as fh:
            written.append(fh.write("data"))
    assert written == [] and sorted(os.listdir(tmp_path)) == ["out.xml"]
    assert list(folder.iterdir()) == []


def test_atomic_write_respects_umask(tmp_path):
    old = os.umask(0o022)
    try:
        p = tmp_path / "g.txt"
        atomic_write_text(p, "x")
        assert (p.stat().st_mode & 0o777) == 0o644
    finally:
        os.umask(old)


def test_atomic_write_all_writes_text_and_bytes_and_makes_folders(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "sub" / "deeper" / "b.bin"
    atomic_write_all({a: "é\n", b: b"\x00\x01"})
    assert a.read_bytes() == "é\n".encode("utf-8") and b.read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["a.txt", "b.bin"]
    with pytest.raises(FileNotFoundError):  # parents=False: the folder must exist
        atomic_write_all({tmp_path / "none" / "c.txt": "x"}, parents=False)
