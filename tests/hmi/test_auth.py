"""Tokens, roles, the bind policy and the rate limit (jumboctl.hmi._auth)."""

from __future__ import annotations

from pathlib import Path

import pytest

from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.hmi import Role, TokenStore, check_bind, new_token, token_digest
from jumboctl.hmi._auth import RateLimiter, is_loopback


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
