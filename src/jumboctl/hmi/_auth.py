"""Who may do what on the HMI: tokens, roles, the bind policy and the command rate limit.

Roles: ``viewer`` (read only) and ``operator`` (commands). A token file (TOML) lists the
holders; a token is stored as its SHA-256 (``sha256 = "<hex>"``) or, for a test rig, in
clear (``token = "..."``):

    [[token]]
    name = "cab"
    role = "operator"
    sha256 = "9f86d081884c7d65..."

Checking a token hashes it and compares the digest with EVERY stored digest in constant time
(hmac.compare_digest, no early exit), so the time taken does not depend on how much of a
token matched. Secrets are never logged or echoed: errors name the file, line and holder.
Without any token the server only binds a loopback address (`check_bind`), and an anonymous
client gets the ``--anonymous`` role.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import math
import re
import secrets
import time
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from jumboctl._config import load_toml
from jumboctl._io import read_text_capped
from jumboctl.errors import ConfigFormatError, ParameterError


class Role(StrEnum):
    """An HMI role; a str."""

    VIEWER = "viewer"
    OPERATOR = "operator"


@dataclass(frozen=True)
class Identity:
    """An authenticated client: holder name and role."""

    name: str
    role: Role

    @property
    def source(self) -> str:
        """How commands from this client are signed in the status memory."""
        return f"hmi:{self.name}({self.role.value})"


_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_NAME = re.compile(r"^[A-Za-z0-9_.@-]{1,64}$")


def token_digest(token: str) -> str:
    """SHA-256 of a token, hex (what a token file stores)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token() -> str:
    """A fresh random token (256 bits, URL-safe)."""
    return secrets.token_urlsafe(32)


class TokenStore:
    """The holders of HMI tokens: name -> (role, SHA-256 digest)."""

    def __init__(self, holders: dict[str, tuple[Role, str]] | None = None) -> None:
        self._holders: list[tuple[str, Role, bytes]] = []
        for name, (role, digest) in (holders or {}).items():
            self._holders.append((name, Role(role), bytes.fromhex(digest)))

    @classmethod
    def from_tokens(cls, tokens: dict[str, tuple[str, str]]) -> TokenStore:
        """From clear tokens: name -> (role, token) (tests, a throw-away rig)."""
        out: dict[str, tuple[Role, str]] = {}
        for name, (role, tok) in tokens.items():
            if role not in Role.__members__.values():
                raise ParameterError(f"tokens.{name}.role", role, "viewer | operator")
            if len(tok) < 16:
                raise ParameterError(f"tokens.{name}.token", "<hidden>", "at least 16 characters")
            out[name] = (Role(role), token_digest(tok))
        return cls(out)

    @classmethod
    def from_file(cls, path: str | Path) -> TokenStore:
        """Read a token file (module docstring); errors name the file, line and holder."""
        p = Path(path)
        data = load_toml(p)  # the input policy: size cap, nesting, BOM (jumboctl._io)
        try:
            text = read_text_capped(p).splitlines()
        except ConfigFormatError:  # read once already; only the line numbers come from here
            text = []
        entries = data.get("token")
        extra = sorted(set(data) - {"token"})
        if extra:
            raise ConfigFormatError(p, _line_of(text, extra[0]), f"unknown key {extra[0]!r}")
        if not isinstance(entries, list) or not entries:
            raise ConfigFormatError(p, None, "no [[token]] entries")
        holders: dict[str, tuple[Role, str]] = {}
        for k, e in enumerate(entries):
            line = _nth_table_line(text, k)
            if not isinstance(e, dict):
                raise ConfigFormatError(p, line, "a [[token]] entry must be a table")
            unknown = sorted(set(e) - {"name", "role", "sha256", "token"})
            if unknown:
                raise ConfigFormatError(p, line, f"token entry: unknown key {unknown[0]!r}")
            name = e.get("name")
            if not isinstance(name, str) or not _NAME.match(name):
                raise ConfigFormatError(p, line, f"token entry: bad name {name!r} "
                                        "(1-64 of letters, digits, _ . @ -)")  # fmt: skip
            if name in holders:
                raise ConfigFormatError(p, line, f"token entry: duplicate name {name!r}")
            role = e.get("role")
            if role not in ("viewer", "operator"):
                raise ConfigFormatError(p, line, f"token {name!r}: role {role!r}; allowed: "
                                        "viewer, operator")  # fmt: skip
            if ("sha256" in e) == ("token" in e):
                why = f"token {name!r}: give exactly one of sha256, token"
                raise ConfigFormatError(p, line, why)
            if "sha256" in e:
                digest = e["sha256"]
                if not isinstance(digest, str) or not _HEX64.match(digest.lower()):
                    why = f"token {name!r}: sha256 must be 64 hex digits"
                    raise ConfigFormatError(p, line, why)
                digest = digest.lower()
            else:
                tok = e["token"]
                if not isinstance(tok, str) or len(tok) < 16:
                    raise ConfigFormatError(p, line, f"token {name!r}: token must be a string of "
                                            "at least 16 characters")  # fmt: skip
                digest = token_digest(tok)
            holders[name] = (Role(role), digest)
        return cls(holders)

    def __len__(self) -> int:
        return len(self._holders)

    def authenticate(self, token: str | None) -> Identity | None:
        """The holder of ``token``, or None; constant time over the stored digests."""
        if not token or not isinstance(token, str) or len(token) > 512:
            return None
        d = hashlib.sha256(token.encode("utf-8")).digest()
        found: Identity | None = None
        for name, role, digest in self._holders:  # every digest compared: no early exit
            if hmac.compare_digest(d, digest):
                found = Identity(name, role)
        return found


def _line_of(text: list[str], key: str) -> int | None:
    for i, ln in enumerate(text, 1):
        if ln.strip().startswith(key):
            return i
    return None


def _nth_table_line(text: list[str], k: int) -> int | None:
    n = -1
    for i, ln in enumerate(text, 1):
        if ln.strip().startswith("[[token]]"):
            n += 1
            if n == k:
                return i
    return None


LOOPBACK_NAMES = ("localhost",)
#: addresses that bind every interface
WILDCARDS = ("0.0.0.0", "::", "[::]")


def is_loopback(host: str) -> bool:
    """True for a loopback address or 'localhost'."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(
    host: str,
    tokens: TokenStore | None,
    anonymous: str | None = "auto",
    allow_hosts: tuple[str, ...] | list[str] = (),
) -> None:
    """Refuse a non-loopback bind without tokens, with anonymous operators, or on every
    interface without the Host names clients use (ParameterError naming the way out)."""
    if is_loopback(host):
        return
    if not (tokens and len(tokens)):
        raise ParameterError(
            "--host", host,
            "a loopback address (127.0.0.1, ::1, localhost) unless --tokens gives the HMI's "
            "tokens: every client on the network must authenticate",
        )  # fmt: skip
    if anonymous == "operator":
        raise ParameterError(
            "--anonymous", anonymous, "viewer or none when binding a non-loopback address"
        )
    if host in WILDCARDS and not allow_hosts:
        raise ParameterError(
            "--allow-host", None,
            f"the names or addresses clients use (repeatable) when binding {host}: the server "
            "answers no other Host (no DNS rebinding)",
        )  # fmt: skip


class RateLimiter:
    """Token bucket per client: ``rate`` commands per second, bursts of ``burst``."""

    def __init__(self, rate: float = 20.0, burst: float = 40.0) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ParameterError("command_rate", rate, "> 0 commands per second")
        if not (math.isfinite(burst) and burst >= 1):
            raise ParameterError("command_burst", burst, ">= 1")
        self.rate = rate
        self.burst = burst
        self._buckets: dict[str, tuple[float, float]] = {}

    def allow(self, key: str, now: float | None = None) -> bool:
        """Take one command from key's bucket; False when it is empty."""
        t = time.monotonic() if now is None else now
        level, last = self._buckets.get(key, (self.burst, t))
        level = min(self.burst, level + (t - last) * self.rate)
        ok = level >= 1.0
        self._buckets[key] = (level - 1.0 if ok else level, t)
        if len(self._buckets) > 10_000:  # forget idle clients (bounded memory)
            self._buckets = {k: v for k, v in self._buckets.items() if t - v[1] < 60.0}
        return ok
