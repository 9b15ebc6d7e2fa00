"""Tokens, roles, the bind policy and the rate limit (jumboctl.hmi._auth)."""

from __future__ import annotations

from pathlib import Path

import pytest

from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.hmi import Role, TokenStore, check_bind, new_token, token_digest
from jumboctl.hmi._auth import (
    RateLimiter,
    Throttle,
    canonical_host,
    check_allow_hosts,
    is_loopback,
    is_wildcard,
)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "tokens.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_token_file_roles_and_digests(tmp_path: Path) -> None:
    op, vw = new_token(), new_token()
    p = _write(
        tmp_path,
        f"""
[[token]]
name = "cab"
role = "operator"
sha256 = "{token_digest(op)}"

[[token]]
name = "office"
role = "viewer"
token = "{vw}"
""",
    )
    store = TokenStore.from_file(p)
    assert len(store) == 2
    a, b = store.authenticate(op), store.authenticate(vw)
    assert a is not None and (a.name, a.role) == ("cab", Role.OPERATOR)
    assert b is not None and (b.name, b.role) == ("office", Role.VIEWER)
    assert a.source == "hmi:cab(operator)"
    for bad in (None, "", op[:-1], op + "x", vw.upper(), "x" * 600):
        assert store.authenticate(bad) is None


@pytest.mark.parametrize(
    ("body", "line", "words"),
    [
        ('[[token]]\nname = "a"\nrole = "boss"\ntoken = "0123456789abcdef"\n', 1, "role 'boss'"),
        ('[[token]]\nname = "a"\nrole = "viewer"\n', 1, "exactly one of sha256, token"),
        ('[[token]]\nname = "a"\nrole = "viewer"\ntoken = "short"\n', 1, "at least 16"),
        ('[[token]]\nname = "a"\nrole = "viewer"\nsha256 = "abc"\n', 1, "64 hex digits"),
        ('\n\n[[token]]\nname = "a b"\nrole = "viewer"\ntoken = "0123456789abcdef"\n', 3,
         "bad name"),
        ('[[token]]\nname = "a"\nrole = "viewer"\ntoken = "0123456789abcdef"\n'
         '[[token]]\nname = "a"\nrole = "viewer"\ntoken = "0123456789abcdeX"\n', 5, "duplicate"),
        ('[[token]]\nname = "a"\nrole = "viewer"\ntoken = "0123456789abcdef"\nx = 1\n', 1,
         "unknown key 'x'"),
        ('[[token]\n', 1, "TOML syntax error"),
    ],
)  # fmt: skip
def test_token_file_errors_name_file_and_line(
    tmp_path: Path, body: str, line: int, words: str
) -> None:
    p = _write(tmp_path, body)
    with pytest.raises(ConfigFormatError) as ei:
        TokenStore.from_file(p)
    assert ei.value.path == str(p)
    assert ei.value.line == line
    assert words in str(ei.value)
    assert "0123456789abcde" not in str(ei.value)  # a secret is never echoed


def test_bind_policy() -> None:
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert is_loopback(host)
        check_bind(host, None)
    store = TokenStore.from_tokens({"cab": ("operator", "0123456789abcdef")})
    with pytest.raises(ParameterError, match="--tokens"):
        check_bind("0.0.0.0", None)
    with pytest.raises(ParameterError, match="--tokens"):
        check_bind("192.168.1.20", TokenStore())
    check_bind("192.168.1.20", store)
    with pytest.raises(ParameterError, match="--allow-host"):
        check_bind("0.0.0.0", store)  # every interface: the Host names must be given
    check_bind("0.0.0.0", store, "auto", ("rig-cab.local",))
    with pytest.raises(ParameterError, match="--anonymous"):
        check_bind("0.0.0.0", store, "operator", ("rig-cab.local",))


def test_rate_limiter_bucket() -> None:
    rl = RateLimiter(rate=10.0, burst=5.0)
    assert all(rl.allow("a", now=0.0) for _ in range(5))
    assert not rl.allow("a", now=0.0)
    assert rl.allow("b", now=0.0)  # per client
    assert rl.allow("a", now=0.1)  # refilled one
    assert not rl.allow("a", now=0.1)
    with pytest.raises(ParameterError):
        RateLimiter(rate=0.0)


@pytest.mark.parametrize(
    "host", ["0", "", "::0", "::", "[::]", "0.0.0.0", "000.0.0.0", "0:0::0", "::ffff:0.0.0.0",
             " 0.0.0.0 "],
)  # fmt: skip
def test_every_spelling_of_every_interface_needs_allow_host(host: str) -> None:
    store = TokenStore.from_tokens({"cab": ("operator", "0123456789abcdef")})
    assert is_wildcard(host) and not is_loopback(host)
    assert canonical_host(host) in ("0.0.0.0", "::")
    with pytest.raises(ParameterError, match="--tokens"):
        check_bind(host, None)
    with pytest.raises(ParameterError, match="--allow-host"):
        check_bind(host, store)
    check_bind(host, store, "viewer", ("rig-cab.local",))


def test_host_spellings_and_allow_host_names() -> None:
    assert canonical_host("127.1") == "127.0.0.1" and is_loopback("127.1")
    assert canonical_host("[::1]") == "::1" and is_loopback("[::1]")
    assert canonical_host("Rig-Cab.LOCAL") == "rig-cab.local"
    assert not is_wildcard("192.168.1.20") and not is_loopback("192.168.1.20")
    for bad in ("*", "a b", "x/y", "[::1", "a:b"):
        with pytest.raises(ParameterError, match="--host"):
            canonical_host(bad)
    assert check_allow_hosts(["Rig.local", "::1", "10.0.0.1"]) == ("rig.local", "[::1]",
                                                                   "10.0.0.1")  # fmt: skip
    store = TokenStore.from_tokens({"cab": ("operator", "0123456789abcdef")})
    for bad in ("*", "*.local", "", "a b", "http://x"):
        with pytest.raises(ParameterError, match="--allow-host"):
            check_bind("0.0.0.0", store, "viewer", (bad,))  # the Host check is never off
        with pytest.raises(ParameterError, match="--allow-host"):
            check_bind("127.0.0.1", None, "auto", (bad,))


def test_throttle_counts_the_repeats() -> None:
    out: list[tuple[str, str]] = []
    th = Throttle(lambda s, t: out.append((s, t)), period=1.0, max_keys=2)
    assert th.note("a", "hmi:a", "x: refused", now=0.0)
    for k in range(5):
        assert not th.note("a", "hmi:a", "x: refused", now=0.1 + k * 0.1)
    assert out == [("hmi:a", "x: refused")]
    th.flush(now=0.9)
    assert len(out) == 1  # the period has not ended
    th.flush(now=1.0)
    assert out[-1] == ("hmi:a", "x: refused (and 5 more like it within 1 s)")
    assert th.note("a", "hmi:a", "x: refused", now=1.5)  # a new period: written at once
    th.flush(now=3.0)
    assert len(out) == 3  # no repeats: no count line
    # beyond max_keys, the rest share one key: a flood of clients is bounded too
    th.note("b", "hmi:b", "t", now=4.0)
    th.note("c", "hmi:c", "t", now=4.0)
    th.note("d", "hmi:d", "t", now=4.0)
    th.note("e", "hmi:e", "t", now=4.0)
    th.flush(now=5.0)
    assert out[-1] == ("hmi:many-clients", "t (and 1 more like it within 1 s)")
    n = len(out)
    assert th.note("f", "hmi:f", "y", now=6.0, write_first=False)  # first: the caller records it
    assert len(out) == n
