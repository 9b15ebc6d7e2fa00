"""Numba's on-disk cache, one folder per version of jumboctl's source.

Numba keys a cached function by its own file's time stamp and size only. A module-level constant
it reads from ANOTHER module (an array width such as ``N_GS`` in ``rig/_motion.py`` used by
``rig/_runtime.py``) is frozen into the machine code, so after an update that changes the
constant but not the caller's file, the old cache is loaded and computes with the old value
(seen here: a merge widened two state vectors and the cached fast task read the wrong slots).
The cure is a cache folder keyed by a hash of every ``.py`` file of the package: any change of
the source is a new folder, compiled afresh; an unchanged source reuses its folder. The newest
few folders are kept, older ones removed. A user's own ``NUMBA_CACHE_DIR`` is left alone.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

from jumboctl._io import read_bytes_capped

KEEP = 8  # folders of other source versions kept (worktrees, branches)


def source_key(root: Path) -> str:
    """A hash of the names and contents of every ``.py`` file under `root` (16 hex digits)."""
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(read_bytes_capped(p))
        h.update(b"\0")
    return h.hexdigest()[:16]


def cache_base() -> Path:
    """Where the folders live: ``$XDG_CACHE_HOME/jumboctl/numba`` (``~/.cache`` by default)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg or Path.home() / ".cache") / "jumboctl" / "numba"


def configure(root: Path | None = None) -> str | None:
    """Point numba at this source's cache folder (before any function is compiled); the
    folder, or None when the user chose one or no folder can be made (numba's default then)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = root or Path(__file__).parent
    try:
        base = cache_base()
        d = base / f"{source_key(root)}-py{sys.version_info[0]}{sys.version_info[1]}"
        d.mkdir(parents=True, exist_ok=True)
        os.utime(d)
    except OSError:
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(d)  # also for the processes this one starts
    cfg = sys.modules.get("numba.core.config")
    if cfg is not None:  # numba imported before jumboctl: its config is already read
        cfg.CACHE_DIR = str(d)  # type: ignore[attr-defined]
    _prune(base, d)
    return str(d)


def _prune(base: Path, keep: Path) -> None:
    try:
        others = sorted((p for p in base.iterdir() if p.is_dir() and p != keep),
                        key=lambda p: p.stat().st_mtime, reverse=True)  # fmt: skip
    except OSError:
        return
    for p in others[KEEP:]:
        shutil.rmtree(p, ignore_errors=True)
