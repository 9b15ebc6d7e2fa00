"""jumboctl._cachedir: numba's cache folder follows the whole source, not one file."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from jumboctl import _cachedir


def _tree(root: Path, width: int) -> Path:
    (root / "rig").mkdir(parents=True)
    (root / "rig" / "_motion.py").write_text(f"N_GS = {width}\n")
    (root / "rig" / "_runtime.py").write_text("from ._motion import N_GS\n")
    return root


def test_a_constant_changed_in_another_module_is_a_new_key(tmp_path: Path) -> None:
    a = _tree(tmp_path / "a", 9)
    b = _tree(tmp_path / "b", 11)
    same = _tree(tmp_path / "c", 9)
    assert _cachedir.source_key(a) != _cachedir.source_key(b)  # the caller's file is unchanged
    assert _cachedir.source_key(a) == _cachedir.source_key(same)
    (same / "rig" / "extra.py").write_text("")
    assert _cachedir.source_key(a) != _cachedir.source_key(same)  # a new file counts too


def test_configure_makes_the_folder_and_keeps_the_newest(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    base = _cachedir.cache_base()
    for i in range(_cachedir.KEEP + 3):
        (base / f"old{i:02d}").mkdir(parents=True)
        os.utime(base / f"old{i:02d}", (1e9 + i, 1e9 + i))
    d = _cachedir.configure(_tree(tmp_path / "src", 9))
    assert d is not None and Path(d).is_dir() and Path(d).parent == base
    assert os.environ["NUMBA_CACHE_DIR"] == d
    left = sorted(p.name for p in base.iterdir() if p != Path(d))
    assert left == [f"old{i:02d}" for i in range(3, _cachedir.KEEP + 3)]  # the oldest removed


def test_a_users_cache_dir_is_left_alone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _cachedir.configure(_tree(tmp_path / "src", 9)) is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    assert not (tmp_path / "xdg").exists()


def test_the_running_package_uses_its_own_folder() -> None:
    import jumboctl

    root = Path(jumboctl.__file__).parent
    d = os.environ.get("NUMBA_CACHE_DIR", "")
    assert _cachedir.source_key(root) in d or not d.startswith(str(_cachedir.cache_base()))
