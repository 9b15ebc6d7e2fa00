"""Who may do what on the HMI: tokens, roles, the bind policy and the command rate limit.

Roles: ``viewer`` (read only) and ``operator`` (commands). A token file (TOML) lists the
holders; a token is stored as its SHA-256 (``sha256 = "<hex>"``) or, for a test rig, in
clear (``token = "..."``):

    [[token]]
    name = "cab"
    role = "operator"
    station = "cab"          # optional: cab | remote | office (default remote)
    sha256 = "9f86d081884c7d65..."

Checking a token hashes it and compares the digest with EVERY stored digest in constant time
(hmac.compare_digest, no early exit), so the time taken does not depend on how much of a
token matched. Secrets are never logged or echoed: errors name the file, line and holder.
Without any token the server only binds a loopback address (`check_bind`), and an anonymous
client gets the ``--anonymous`` role. Every spelling of "every interface" ('', '0', '::0',
'[::]', ...; `canonical_host`) is one; it needs the Host names clients use (--allow-host,
names and addresses only: never a wildcard). `RateLimiter` is the commands' token bucket,
`Throttle` what keeps a flood of records (refusals, 401s, e-stops) to one line a second with
its count.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import math
import re
import secrets
import socket
import threading
import time
from collections.abc import Callable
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


#: the stations a client may command from (one holds control at a time: jumboctl.runtime)
STATIONS = ("cab", "remote", "office")


@dataclass(frozen=True)
class Identity:
    """An authenticated client: holder name, role and the station it commands from."""

    name: str
    role: Role
    station: str = "remote"

    @property
    def source(self) -> str:
        """How commands from this client are signed in the status memory."""
        return f"hmi:{self.name}({self.role.value})"

    def wire(self) -> dict[str, str]:
        """As the runtime's command frames carry the sender (jumboctl.runtime._host.Who)."""
        return {"name": self.name, "role": self.role.value, "station": self.station,
                "source": self.source}  # fmt: skip


_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_NAME = re.compile(r"^[A-Za-z0-9_.@-]{1,64}$")


def token_digest(token: str) -> str:
    """SHA-256 of a token, hex (what a token file stores)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token() -> str:
    """A fresh random token (256 bits, URL-safe)."""
    return secrets.token_urlsafe(32)


class TokenStore:
    """The holders of HMI tokens: name -> (role, SHA-256 digest[, station])."""

    def __init__(self, holders: dict[str, tuple[Role, str] | tuple[Role, str, str]] | None = None
                 ) -> None:  # fmt: skip
        self._holders: list[tuple[str, Role, bytes, str]] = []
        for name, h in (holders or {}).items():
            station = h[2] if len(h) > 2 else "remote"  # type: ignore[misc]
            self._holders.append((name, Role(h[0]), bytes.fromhex(h[1]), station))

    @classmethod
    def from_tokens(cls, tokens: dict[str, tuple[str, ...]]) -> TokenStore:
        """From clear tokens: name -> (role, token) (tests, a throw-away rig)."""
        out: dict[str, tuple[Role, str, str]] = {}
        for name, (role, tok, *rest) in tokens.items():
            if role not in Role.__members__.values():
                raise ParameterError(f"tokens.{name}.role", role, "viewer | operator")
            if len(tok) < 16:
                raise ParameterError(f"tokens.{name}.token", "<hidden>", "at least 16 characters")
            station = rest[0] if rest else "remote"
            if station not in STATIONS:
                raise ParameterError(f"tokens.{name}.station", station, " | ".join(STATIONS))
            out[name] = (Role(role), token_digest(tok), station)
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
        holders: dict[str, tuple[Role, str, str]] = {}
        for k, e in enumerate(entries):
            line = _nth_table_line(text, k)
            if not isinstance(e, dict):
                raise ConfigFormatError(p, line, "a [[token]] entry must be a table")
            unknown = sorted(set(e) - {"name", "role", "sha256", "token", "station"})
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
            station = e.get("station", "remote")
            if station not in STATIONS:
                raise ConfigFormatError(p, line, f"token {name!r}: station {station!r}; "
                                        f"allowed: {', '.join(STATIONS)}")  # fmt: skip
            holders[name] = (Role(role), digest, station)
        return cls(holders)

    def __len__(self) -> int:
        return len(self._holders)

    def authenticate(self, token: str | None) -> Identity | None:
        """The holder of ``token``, or None; constant time over the stored digests."""
        if not token or not isinstance(token, str) or len(token) > 512:
            return None
        d = hashlib.sha256(token.encode("utf-8")).digest()
        found: Identity | None = None
        for name, role, digest, station in self._holders:  # every digest compared
            if hmac.compare_digest(d, digest):
                found = Identity(name, role, station)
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
#: the canonical spellings of "every interface" (every other spelling maps to one of these)
WILDCARDS = ("0.0.0.0", "::")


def canonical_host(host: str) -> str:
    """The address ``host`` binds, in one spelling: a wildcard in any spelling ('', '0', '::0',
    '[::]', '0.0.0.0', '000.0.0.0') becomes 0.0.0.0 or ::; an IP address its compressed form
    (brackets dropped); a name is returned as given (lower case). ParameterError if ``host``
    is not a string a socket could bind."""
    h = host.strip().lower() if isinstance(host, str) else host
    if not isinstance(h, str) or any(c.isspace() for c in h) or "/" in h or "*" in h:
        raise ParameterError("--host", host, "an IP address or a host name")
    if h in ("", "[]"):
        return "0.0.0.0"
    bare = h[1:-1] if h.startswith("[") and h.endswith("]") else h
    try:
        ip = ipaddress.ip_address(bare)
    except ValueError:
        ip = None
    if ip is None and ":" not in bare:
        try:  # the forms the C library's inet_aton takes too: '0', '127.1', '0x7f.0.0.1'
            ip = ipaddress.IPv4Address(socket.inet_aton(bare))
        except OSError:
            ip = None
    if ip is None:
        if ":" in bare or not _HOSTNAME.match(bare):
            raise ParameterError("--host", host, "an IP address or a host name")
        return bare
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped  # ::ffff:0.0.0.0 is 0.0.0.0
    return str(ip)


def is_wildcard(host: str) -> bool:
    """True if binding ``host`` binds every interface (any spelling, canonical_host)."""
    try:
        h = canonical_host(host)
    except ParameterError:
        return False
    return h in WILDCARDS


def is_loopback(host: str) -> bool:
    """True for a loopback address in any spelling, or 'localhost'."""
    try:
        h = canonical_host(host)
    except ParameterError:
        return False
    if h in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def check_allow_hosts(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The --allow-host names, lower case; ParameterError for a wildcard ('*', '*.x') or
    anything that is not a host name or an address: the Host check is never switched off."""
    out = []
    for n in names:
        v = n.strip().lower() if isinstance(n, str) else ""
        bare = v[1:-1] if v.startswith("[") and v.endswith("]") else v
        ok = bool(bare) and "*" not in bare and (_HOSTNAME.match(bare) is not None
                                                or _is_ip(bare))  # fmt: skip
        if not ok:
            raise ParameterError(
                "--allow-host", n, "a host name or address clients use (no wildcard: every "
                "name is given, so the Host check stays on)",
            )  # fmt: skip
        if _is_ip(bare) and ":" in bare:
            v = f"[{ipaddress.ip_address(bare)}]"
        out.append(v)
    return tuple(out)


def _is_ip(s: str) -> bool:
    try:
        ipaddress.ip_address(s)
    except ValueError:
        return False
    return True


_LABEL = r"[a-z0-9_][a-z0-9_-]{0,62}"
_HOSTNAME = re.compile(rf"^(?=.{{1,253}}$){_LABEL}(\.{_LABEL})*\.?$")


def check_bind(
    host: str,
    tokens: TokenStore | None,
    anonymous: str | None = "auto",
    allow_hosts: tuple[str, ...] | list[str] = (),
) -> None:
    """Refuse a non-loopback bind without tokens, with anonymous operators, or on every
    interface (any spelling) without the Host names clients use; refuse a wildcard Host
    name (ParameterError naming the way out)."""
    check_allow_hosts(allow_hosts)
    canonical_host(host)  # a bad spelling is refused before anything else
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
    if is_wildcard(host) and not allow_hosts:
        raise ParameterError(
            "--allow-host", None,
            f"the names or addresses clients use (repeatable) when binding {host!r} (every "
            "interface): the server answers no other Host (no DNS rebinding)",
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


class Throttle:
    """Records into the status memory at most once per ``period`` s per key; the repeats in
    between are counted and written as one line when the period ends (``flush``), so a flood
    is on record with its size but cannot flood the memory. At most ``max_keys`` keys at a
    time; beyond, the rest share one key (``"*"``)."""

    def __init__(self, write: Callable[[str, str], None], period: float = 1.0,
                 max_keys: int = 64) -> None:  # fmt: skip
        self.write = write  # write(source, text)
        self.period = period
        self.max_keys = max_keys
        self._open: dict[str, list] = {}  # key -> [t0, repeats, source, text]
        self._lock = threading.Lock()

    def note(self, key: str, source: str, text: str, now: float | None = None,
             write_first: bool = True) -> bool:  # fmt: skip
        """One event; True if it is the first of its period (written now unless
        ``write_first`` is False: the caller records it some other way)."""
        t = time.monotonic() if now is None else now
        self.flush(t)
        with self._lock:
            if key not in self._open and len(self._open) >= self.max_keys:
                key, source = "*", "hmi:many-clients"
            w = self._open.get(key)
            if w is None:
                self._open[key] = [t, 0, source, text]
                first = True
            else:
                w[1] += 1
                w[3] = text
                first = False
        if first and write_first:
            self.write(source, text)
        return first

    def flush(self, now: float | None = None) -> None:
        """Write the counts of every period that has ended."""
        t = time.monotonic() if now is None else now
        done = []
        with self._lock:
            for k, w in list(self._open.items()):
                if t - w[0] >= self.period:
                    del self._open[k]
                    if w[1]:
                        done.append(w)
        for _t0, n, source, text in done:
            self.write(source, f"{text} (and {n} more like it within {self.period:g} s)")
