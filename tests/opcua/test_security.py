"""Security of the OPC UA server: the certificate made once and kept 0600, the None policy
and anonymous sessions only when asked for (and then read-only), X.509 user certificates,
and the configuration's refusals."""

from __future__ import annotations

import asyncio
import os
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from asyncua import Client, ua
from cryptography import x509

from jumboctl.errors import ParameterError
from jumboctl.hmi import Identity, Role
from jumboctl.opcua import (
    APP_URI,
    RIG_NS,
    OpcUaConfig,
    load_user_certificates,
    server_certificate,
)

from .conftest import Rig, client_certificate, connect, start_rig


@pytest.fixture(scope="module")
def open_rig(rig: Rig, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    """A second server on the same rig: the None policy on loopback, anonymous sessions, one
    X.509 user certificate (an operator) and a trust list of client application certificates
    (the tests' own), all made by asyncua's generator."""
    tmp = tmp_path_factory.mktemp("open")
    (tmp / "user").mkdir()
    (tmp / "trusted").mkdir()
    cert, _ = client_certificate(tmp / "user")
    app_cert, _ = client_certificate(tmp)  # the channel certificate start_rig's clients use
    shutil.copy(app_cert, tmp / "trusted" / "client.der")
    certs = load_user_certificates([("shift-lead", "operator", cert)])
    assert list(certs.values()) == [Identity("shift-lead", Role.OPERATOR)]
    r = start_rig(tmp, svc=rig.svc, insecure_loopback=True, anonymous=True, certs=certs,
                  trust=str(tmp / "trusted"))  # fmt: skip
    yield r
    r.stop()


def test_the_server_certificate_is_made_once_and_private(rig: Rig) -> None:
    cert_p, key_p = rig.pki / "server_cert.der", rig.pki / "server_key.pem"
    for p in (cert_p, key_p):
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o600
    cert = x509.load_der_x509_certificate(cert_p.read_bytes())
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert APP_URI in san.get_values_for_type(x509.UniformResourceIdentifier)
    assert "127.0.0.1" in [str(a) for a in san.get_values_for_type(x509.IPAddress)]
    assert rig.srv.cert_made
    before = cert_p.read_bytes()
    # a restart on the same folder keeps it (what the server calls in init)
    assert server_certificate(rig.pki, APP_URI, ["127.0.0.1"]) == (cert_p, key_p, False)
    assert cert_p.read_bytes() == before
    # another application URI: a new certificate
    assert server_certificate(rig.pki.parent / "pki2", "urn:other", ["127.0.0.1"])[2]


def test_insecure_loopback_offers_none_and_anonymous_is_read_only(open_rig: Rig) -> None:
    async def go() -> None:
        c = Client(open_rig.url, timeout=5)  # no security, no user
        await c.connect()
        try:
            ns = await c.get_namespace_index(RIG_NS)
            st = await c.get_node(ua.NodeId("Jumbo.Status.State", ns)).read_value()
            assert st == open_rig.svc.snapshot_data["state"]
            cmds = c.get_node(ua.NodeId("Jumbo.Commands", ns))
            for m in ("EStop", "Stop"):  # read-only: not even the e-stop
                with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                    await cmds.call_method(f"{ns}:{m}")
        finally:
            await c.disconnect()

    asyncio.run(go())


def test_an_x509_user_certificate_logs_in_with_its_role(open_rig: Rig, tmp_path: Path) -> None:
    user = open_rig.pki.parent / "user"
    cert, key = user / "client_cert.der", user / "client_key.pem"
    other_cert, other_key = client_certificate(tmp_path)  # a certificate nobody listed

    async def go() -> None:
        c = await connect(open_rig, cert_user=(cert, key))
        try:
            ns = await c.get_namespace_index(RIG_NS)
            out = await c.get_node(ua.NodeId("Jumbo.Commands", ns)).call_method(f"{ns}:Stop")
            assert out[0] is True
        finally:
            await c.disconnect()
        with pytest.raises(ua.UaError):
            await connect(open_rig, cert_user=(other_cert, other_key))

    asyncio.run(go())


def test_only_trusted_client_certificates_open_a_secure_channel(
    open_rig: Rig, tmp_path: Path
) -> None:
    stranger = client_certificate(tmp_path)  # valid, but not in the trust folder
    user = open_rig.pki.parent / "user"

    async def go() -> None:
        with pytest.raises((ua.UaError, OSError, TimeoutError)):
            c = await connect(open_rig, cert_user=(user / "client_cert.der",
                                                   user / "client_key.pem"),
                              app_cert=stranger)  # fmt: skip
            await c.disconnect()

    asyncio.run(go())


@pytest.mark.parametrize(("kw", "key"), [
    ({"host": "0.0.0.0", "insecure_loopback": True}, "host"),
    ({"port": 0}, "port"),
    ({"update_hz": 100.0}, "update_hz"),
    ({"year_of_construction": 20}, "year_of_construction"),
])  # fmt: skip
def test_the_configuration_names_what_is_wrong(kw: dict[str, Any], key: str) -> None:
    with pytest.raises(ParameterError) as ei:
        OpcUaConfig(**kw)
    assert ei.value.key == key


def test_a_user_certificate_file_that_is_not_one_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "junk.pem"
    bad.write_text("not a certificate")
    with pytest.raises(ParameterError, match=r"junk\.pem"):
        load_user_certificates([("a", "operator", bad)])
    with pytest.raises(ParameterError, match=r"viewer\|operator"):
        load_user_certificates([("a", "root", bad)])
