"""Security of the OPC UA server: the certificate made once and kept 0600, the None policy
and anonymous sessions only when asked for (and then read-only), X.509 user certificates,
and the configuration's refusals."""

from __future__ import annotations

import asyncio
import os
import stat
from pathlib import Path
from typing import Any

import pytest
from asyncua import Client, ua
from cryptography import x509

from jumboctl.errors import ParameterError
from jumboctl.hmi import Identity, Role
from jumboctl.opcua import APP_URI, RIG_NS, OpcUaConfig, load_user_certificates

from .conftest import Rig, client_certificate, connect, start_rig


def test_the_server_certificate_is_made_once_and_private(rig: Rig, tmp_path: Path) -> None:
    cert_p, key_p = rig.pki / "server_cert.der", rig.pki / "server_key.pem"
    for p in (cert_p, key_p):
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o600
    cert = x509.load_der_x509_certificate(cert_p.read_bytes())
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert APP_URI in san.get_values_for_type(x509.UniformResourceIdentifier)
    assert rig.srv.cert_made
    before = cert_p.read_bytes()
    again = start_rig(tmp_path, svc=rig.svc, pki=str(rig.pki))  # a restart: the same PKI
    try:
        assert not again.srv.cert_made and cert_p.read_bytes() == before
    finally:
        again.stop()


def test_insecure_loopback_offers_none_and_anonymous_is_read_only(
    rig: Rig, tmp_path: Path
) -> None:
    extra = start_rig(tmp_path, svc=rig.svc, insecure_loopback=True, anonymous=True)

    async def go() -> None:
        c = Client(extra.url, timeout=5)  # no security, no user
        await c.connect()
        try:
            ns = await c.get_namespace_index(RIG_NS)
            st = await c.get_node(ua.NodeId("Jumbo.Status.State", ns)).read_value()
            assert st == rig.svc.snapshot_data["state"]
            cmds = c.get_node(ua.NodeId("Jumbo.Commands", ns))
            for m in ("EStop", "Stop"):  # read-only: not even the e-stop
                with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                    await cmds.call_method(f"{ns}:{m}")
        finally:
            await c.disconnect()

    try:
        asyncio.run(go())
    finally:
        extra.stop()


def test_an_x509_user_certificate_logs_in_with_its_role(rig: Rig, tmp_path: Path) -> None:
    (tmp_path / "u").mkdir()
    cert, key = client_certificate(tmp_path / "u")  # made by asyncua's generator
    (tmp_path / "o").mkdir()
    other_cert, other_key = client_certificate(tmp_path / "o")
    certs = load_user_certificates([("shift-lead", "operator", cert)])
    assert list(certs.values()) == [Identity("shift-lead", Role.OPERATOR)]
    extra = start_rig(tmp_path, svc=rig.svc, certs=certs)

    async def go() -> None:
        c = await connect(extra, cert_user=(cert, key))
        try:
            ns = await c.get_namespace_index(RIG_NS)
            out = await c.get_node(ua.NodeId("Jumbo.Commands", ns)).call_method(f"{ns}:Stop")
            assert out[0] is True
        finally:
            await c.disconnect()
        with pytest.raises(ua.UaError):  # a certificate nobody listed
            await connect(extra, cert_user=(other_cert, other_key))

    try:
        asyncio.run(go())
    finally:
        extra.stop()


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
