"""The project's file policy: bounded reads and writes that never destroy the target.

Reads
-----
Every file reader goes through `read_bytes_capped` / `read_text_capped`: at most ``limit``
bytes are read (streams such as /dev/zero stop there), and a larger input raises
ConfigFormatError naming the file and the limit. The default limit is `DEFAULT_MAX_BYTES`
(64 MiB); the environment variable ``JUMBOCTL_MAX_INPUT_BYTES`` overrides it for every reader,
and a reader's own ``limit`` argument overrides both. `read_text_capped` drops a leading UTF-8
byte-order mark (spreadsheet programs write one).

Before a text is parsed, `check_nesting` refuses brackets nested deeper than `MAX_NESTING`
(JSON, TOML: the parsers recurse), `check_count` a file with more records than a reader allows,
and `check_sqlite_file` anything that is not an SQLite database file. `load_json` is the one
JSON reader (all of the above, and NaN / Infinity / overflowing numbers refused);
`finite_number` checks one number against its documented range. `READERS` lists every reader
of the project with its format; tests/test_io.py feeds each the same hostile inputs.

Writes
------
Every output file is written by `atomic_write` (or its `_bytes` / `_text` forms): the content
goes to a temporary file in the target's directory, is flushed to disk, and is renamed over the
target (os.replace, atomic on POSIX). A failure removes only the temporary file: whatever stood
at the target is untouched, and the raised OSError names the target path. A directory, a
non-regular file (device, FIFO) or a symbolic link at the target is refused before anything is
written (a link is never written through nor replaced). jumboctl._outputs.check_outputs adds
the checks that need the command's inputs (an output that is an input, by inode).
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import re
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from jumboctl.errors import ConfigFormatError

__all__ = [
    "DEFAULT_MAX_BYTES",
    "ENV_MAX_BYTES",
    "MAX_NESTING",
    "READERS",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_count",
    "check_depth",
    "check_nesting",
    "check_sqlite_file",
    "finite_number",
    "input_limit",
    "load_json",
    "read_bytes_capped",
    "read_text_capped",
]

DEFAULT_MAX_BYTES = 64 * 1024 * 1024
ENV_MAX_BYTES = "JUMBOCTL_MAX_INPUT_BYTES"
_CHUNK = 1 << 20
#: Deepest nesting of brackets (JSON arrays / objects, TOML arrays / inline tables) or tables.
MAX_NESTING = 32
_SQLITE_MAGIC = b"SQLite format 3\x00"

#: Every file reader of the project: (module, function, format). tests/test_io.py imports each
#: and checks that it refuses oversized, deeply nested and malformed input with one line.
READERS: tuple[tuple[str, str, str], ...] = (
    ("jumboctl._config", "load_toml", "toml"),
    ("jumboctl._io", "load_json", "json"),
    ("jumboctl.plan._forms", "read_json_plan", "json"),
    ("jumboctl.plan._forms", "read_csv_plan", "csv"),
    ("jumboctl.plan._iredes", "read_iredes", "xml"),
    ("jumboctl.plan.mwd", "read_mwd_iredes", "xml"),
    ("jumboctl.plan.mwd", "read_mwd_parquet", "parquet"),
    ("jumboctl.fuzzy._fisfile", "read_fis", "fis"),
    ("jumboctl.sim._result", "SimResult.from_csv", "csv"),
    ("jumboctl.sim._result", "SimResult.from_parquet", "parquet"),
    ("jumboctl.tune._montecarlo", "read_store", "parquet"),
    ("jumboctl.rig._memory", "MemoryReader", "sqlite"),
    ("jumboctl.hmi._auth", "TokenStore.from_file", "toml"),
    ("jumboctl.cli.fis", "read_input_csv", "csv"),
    ("jumboctl.bus._log", "decode_log", "candump"),
)


def input_limit(limit: int | None = None) -> int:
    """The byte limit in force: ``limit``, else $JUMBOCTL_MAX_INPUT_BYTES, else the default."""
    if limit is not None:
        return int(limit)
    env = os.environ.get(ENV_MAX_BYTES)
    if env:
        try:
            value = int(env)
        except ValueError:
            value = -1
        if value <= 0:
            from jumboctl.errors import ParameterError

            raise ParameterError(ENV_MAX_BYTES, env, "a positive integer number of bytes")
        return value
    return DEFAULT_MAX_BYTES


def read_bytes_capped(path: str | Path, limit: int | None = None) -> bytes:
    """Bytes of ``path``, at most the limit in force; ConfigFormatError if larger or unreadable."""
    p = Path(path)
    cap = input_limit(limit)
    try:
        with open(p, "rb") as fh:
            chunks: list[bytes] = []
            total = 0
            while total <= cap:
                block = fh.read(min(_CHUNK, cap + 1 - total))
                if not block:
                    break
                chunks.append(block)
                total += len(block)
    except IsADirectoryError as exc:
        raise ConfigFormatError(p, None, "cannot read file: is a directory") from exc
    except OSError as exc:
        raise ConfigFormatError(p, None, f"cannot read file: {exc.strerror or exc}") from exc
    if total > cap:
        raise ConfigFormatError(
            p, None, f"input larger than the limit of {cap} bytes (set {ENV_MAX_BYTES} to raise it)"
        )
    return b"".join(chunks)


def read_text_capped(path: str | Path, limit: int | None = None) -> str:
    """UTF-8 text of ``path`` (capped as `read_bytes_capped`, a leading byte-order mark
    dropped); a decode error names the line."""
    data = read_bytes_capped(path, limit)
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigFormatError(path, line, f"not UTF-8 text (byte {exc.start})") from exc


# TOML/JSON tokens that matter for nesting: strings (basic, literal, multi-line), comments,
# brackets, newlines
_NEST_TOKEN = re.compile(r'"""|\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]')


def check_nesting(text: str, path: str | Path, limit: int = MAX_NESTING) -> None:
    """Refuse, before parsing, brackets nested deeper than ``limit`` (ConfigFormatError with
    the file and line). Strings and comments are skipped; a JSON or TOML text is scanned once
    and the scan stops at the first bracket over the limit."""
    if text.count("[") + text.count("{") <= limit:
        return
    depth = 0
    in_multi: str | None = None
    for m in _NEST_TOKEN.finditer(text):
        tok = m.group()
        if in_multi is not None:
            if tok == in_multi:
                in_multi = None
            continue
        if tok in ('"""', "'''"):
            in_multi = tok
        elif tok in ("[", "{"):
            depth += 1
            if depth > limit:
                line = text.count("\n", 0, m.start()) + 1
                raise ConfigFormatError(
                    path, line, f"nested deeper than {limit} levels (brackets); refused"
                )
        elif tok in ("]", "}"):
            depth = max(0, depth - 1)


def check_depth(obj: Any, path: str | Path, limit: int = MAX_NESTING) -> None:
    """Refuse a parsed value (dicts and lists) nested deeper than ``limit``; no recursion."""
    stack: list[tuple[Any, int]] = [(obj, 0)]
    while stack:
        v, d = stack.pop()
        if d > limit:
            raise ConfigFormatError(path, None, f"nested deeper than {limit} levels; refused")
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list | tuple):
            stack.extend((x, d + 1) for x in v)


def check_count(n: int, limit: int, what: str, path: str | Path) -> None:
    """Refuse, before parsing them, more than ``limit`` records (e.g. CSV rows, XML holes)."""
    if n > limit:
        raise ConfigFormatError(path, None, f"{n} {what}; at most {limit} are read (refused)")


def _parse_float(s: str) -> float:
    v = float(s)
    if not math.isfinite(v):
        raise ValueError(f"number {s[:40]} overflows a double")
    return v


def _parse_constant(name: str) -> float:
    raise ValueError(f"non-finite number {name} in the file")


def load_json(path: str | Path, limit: int | None = None) -> Any:
    """Parse a JSON file under the input policy: capped size, BOM accepted, nesting at most
    `MAX_NESTING`, NaN / Infinity / numbers that overflow a double refused; errors are one
    ConfigFormatError naming the file and the line."""
    return json_from_text(read_text_capped(path, limit), path)


def json_from_text(text: str, path: str | Path) -> Any:
    """`load_json` on text already read (``path`` names it in errors)."""
    check_nesting(text, path)
    try:
        return json.loads(text, parse_constant=_parse_constant, parse_float=_parse_float)
    except json.JSONDecodeError as exc:
        raise ConfigFormatError(path, exc.lineno, f"invalid JSON: {exc.msg}") from None
    except (ValueError, RecursionError) as exc:  # big integers, overflow, constants
        raise ConfigFormatError(path, None, f"invalid JSON: {exc}") from None


def finite_number(
    value: Any, key: str, lo: float = -math.inf, hi: float = math.inf, unit: str = ""
) -> float:
    """``value`` as a float that is finite and within [lo, hi]; ParameterError otherwise."""
    from jumboctl.errors import ParameterError

    rng = f"a finite number in {lo:g} .. {hi:g}{' ' + unit if unit else ''}"
    if isinstance(value, bool):
        raise ParameterError(key, value, rng)
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(key, value, rng) from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ParameterError(key, value, rng)
    return v


def check_sqlite_file(path: str | Path) -> Path:
    """Refuse, before SQLite opens it, a path that is not a regular SQLite 3 database file
    (ConfigFormatError naming the file); a missing file is an OSError. An empty file passes
    (SQLite creates a database in it)."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or "cannot access", str(p)) from exc
    if stat.S_ISDIR(st.st_mode):
        raise OSError(errno.EISDIR, "is a directory (give a file name)", str(p))
    if not stat.S_ISREG(st.st_mode):
        raise ConfigFormatError(p, None, "not a regular file (a database file is expected)")
    if st.st_size == 0:
        return p
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or "cannot read", str(p)) from exc
    if head != _SQLITE_MAGIC:
        raise ConfigFormatError(p, None, "not an SQLite database (no 'SQLite format 3' header)")
    return p


def _check_target(p: Path) -> None:
    try:
        st = p.lstat()
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(p)) from exc
    if stat.S_ISLNK(st.st_mode):
        raise OSError(errno.ELOOP, "is a symbolic link (refusing to write through it)", str(p))
    if stat.S_ISDIR(st.st_mode):
        raise OSError(errno.EISDIR, "is a directory (give a file name)", str(p))
    if not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "not a regular file (refusing to replace it)", str(p))


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Write ``path`` through ``writer(tmp_path)`` and rename it into place; returns ``path``.

    writer writes the whole file at the temporary path it is given (same directory, same
    suffix, so libraries that look at the suffix behave). Raises OSError naming ``path``.
    """
    p = Path(path)
    _check_target(p)
    parent = p.parent if str(p.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=f".tmp{p.suffix}", dir=parent)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(p)) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        with contextlib.suppress(OSError):
            mode = p.stat().st_mode & 0o7777 if p.exists() else 0o666 & ~_umask()
            os.chmod(tmp, mode)
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OSError(exc.errno, exc.strerror or str(exc), str(p)) from exc
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see `atomic_write`)."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see `atomic_write`)."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
