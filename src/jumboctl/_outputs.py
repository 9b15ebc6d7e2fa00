"""Output paths and figures under the project's write policy (jumboctl._io.atomic_write).

The output policy, checked by `check_outputs` before a command does any work:

* no output is the same file as an input or as another output (os.path.samefile, i.e. the
  inode, for files that exist; the resolved path for those that do not);
* no output is a symbolic link (it would be written through or replaced), a directory or a
  device; its nearest existing ancestor is a directory;
* the file type matches the suffix: each kind of output has its suffixes (`SUFFIXES`), so
  `--csv x.txt` or `--plot x.csv` is refused instead of writing another format into it;
* at write time jumboctl._io.atomic_write writes a temporary file and renames it, so a failed
  write leaves the target and every input as they were.

check_output_target is the per-path part; ensure_parent creates missing parent directories;
save_figure writes a matplotlib figure to exactly its path.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from jumboctl._io import atomic_write

#: Suffixes each kind of output may have ("" = no suffix allowed).
SUFFIXES: dict[str, tuple[str, ...]] = {
    "csv": (".csv",),
    "parquet": (".parquet", ".pq"),
    "figure": (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff",
               ".webp", ""),  # what matplotlib's Agg backend writes; none = PNG
    "json": (".json",),
    "toml": (".toml",),
    "plan": (".xml", ".json", ".csv"),
    "sqlite": (".db", ".sqlite", ".sqlite3", ""),
    "urdf": (".urdf", ".xml"),
}



def figure_format(path: str | Path, fig: Any) -> str:
    """The file format for ``path``: its suffix if matplotlib can write it, else 'png'."""
    ext = Path(path).suffix.lower().lstrip(".")
    return ext if ext and ext in fig.canvas.get_supported_filetypes() else "png"


def save_figure(fig: Any, path: str | Path, dpi: float = 110) -> Path:
    """Write ``fig`` to exactly ``path`` (temporary file + rename); returns ``path``.

    The format comes from the suffix (PNG when it has none or an unknown one); matplotlib never
    appends a suffix of its own, so the path returned is the path written. A directory at
    ``path`` is refused, and a failed write leaves the target untouched (OSError naming it).
    """
    check_suffix(path, "figure")
    fmt = figure_format(path, fig)
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt))


def check_output_target(path: str | Path) -> None:
    """Refuse, before any work, an output path that is a directory or a non-regular file.

    The same rule as jumboctl._io.atomic_write applies at write time; checking first means a
    long run is not computed only to be refused. Raises OSError naming ``path``.
    """
    p = Path(path)
    try:
        st = p.lstat()
    except (FileNotFoundError, NotADirectoryError):
        for parent in p.parents:  # the nearest existing ancestor must be a directory
            if parent.exists():
                if not parent.is_dir():
                    why = f"cannot create its directory: {parent} is not a directory"
                    raise OSError(errno.ENOTDIR, why, str(p)) from None
                return
        return
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(p)) from exc
    if stat.S_ISLNK(st.st_mode):
        raise OSError(errno.ELOOP, "is a symbolic link (refusing to write through it)", str(p))
    if stat.S_ISDIR(st.st_mode):
        raise OSError(errno.EISDIR, "is a directory (give a file name)", str(p))
    if not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "not a regular file (refusing to replace it)", str(p))


def check_suffix(path: str | Path, kind: str, flag: str = "") -> None:
    """Refuse an output whose suffix is not one of ``SUFFIXES[kind]`` (OSError naming it)."""
    p = Path(path)
    allowed = SUFFIXES[kind]
    if p.suffix.lower() not in allowed:
        shown = ", ".join(a or "(none)" for a in allowed)
        who = f"{flag} writes {kind}" if flag else f"a {kind} output"
        why = f"suffix {p.suffix or '(none)'!r} does not match the file type ({who}: {shown})"
        raise OSError(errno.EINVAL, why, str(p))


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): compare where they would be
        return os.path.abspath(os.path.realpath(a)) == os.path.abspath(os.path.realpath(b))


def check_outputs(
    outputs: Mapping[str, str | Path | None],
    inputs: Iterable[str | Path | None] = (),
    kinds: Mapping[str, str] | None = None,
) -> None:
    """The output policy (module docstring) for a command, before it does any work.

    outputs: flag (e.g. '--csv') -> path or None (not asked for); inputs: the files the command
    reads (None skipped); kinds: flag -> a key of `SUFFIXES` for the suffix check. Raises
    OSError naming the output path and what it collides with.
    """
    outs = [(f, Path(p)) for f, p in outputs.items() if p is not None]
    ins = [Path(p) for p in inputs if p is not None]
    for flag, p in outs:  # collisions first: they are what would destroy data
        for q in ins:
            if _same(p, q):
                why = f"{flag} is the input file {q} (refusing to overwrite an input)"
                raise OSError(errno.EEXIST, why, str(p))
    for i, (fa, a) in enumerate(outs):
        for fb, b in outs[i + 1 :]:
            if _same(a, b):
                raise OSError(errno.EEXIST, f"{fa} and {fb} are the same file", str(a))
    for flag, p in outs:
        check_output_target(p)
        if kinds and flag in kinds:
            check_suffix(p, kinds[flag], flag)


def ensure_parent(path: str | Path) -> None:
    """Create the missing parent directories of ``path``; an OSError names ``path`` itself."""
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise OSError(exc.errno, f"cannot create its directory {p.parent} ({why})", str(p)) from exc
