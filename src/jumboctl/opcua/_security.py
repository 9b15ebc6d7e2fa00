"""Security of the OPC UA server: its certificate, who a session is, and what a role may do.

- Server certificate (OPC 10000-6, application instance certificate): a self-signed RSA-2048
  X.509 v3 certificate made with `cryptography` on first start, its subjectAltName holding the
  application URI and the host names, stored in the PKI folder with 0600 permissions (key and
  certificate), and loaded again on every later start.
- Users (OPC 10000-4, UserIdentityToken): user name + password, where the password is the
  holder's HMI token, checked against the token file's digests (`jumboctl.hmi.TokenStore`:
  constant time over every digest) and the user name must be the holder's name; X.509 user
  certificates listed with a name and role; anonymous sessions only when enabled, and then
  read-only.
- Roles: a viewer browses, reads, subscribes and calls the e-stop; an operator also calls
  the commands and acknowledges alarms. A refused method call answers Bad_UserAccessDenied.
"""

from __future__ import annotations

import contextvars
import datetime as dt
import ipaddress
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asyncua import ua
from asyncua.crypto.permission_rules import PermissionRuleset, User, UserRole

from jumboctl._io import read_bytes_capped
from jumboctl.hmi._auth import Identity, Role, TokenStore

#: the identity of the session whose request is being processed (set per request)
CALLER: contextvars.ContextVar[RigUser | None] = contextvars.ContextVar(
    "opcua_caller", default=None
)


_X509: contextvars.ContextVar[bool] = contextvars.ContextVar("opcua_x509", default=False)


@dataclass
class RigUser(User):
    """An asyncua session user carrying the HMI identity (None: anonymous, read-only)."""

    identity: Identity | None = None


class CallerRules(PermissionRuleset):
    """Every request of an activated session is allowed to reach the service layer (which
    refuses what a role may not do); records the session's user for the method handlers.
    Administrative services (adding or deleting nodes and references) are refused."""

    _ADMIN = frozenset({
        ua.ObjectIds.AddNodesRequest_Encoding_DefaultBinary,
        ua.ObjectIds.DeleteNodesRequest_Encoding_DefaultBinary,
        ua.ObjectIds.AddReferencesRequest_Encoding_DefaultBinary,
        ua.ObjectIds.DeleteReferencesRequest_Encoding_DefaultBinary,
    })  # fmt: skip

    def check_validity(self, user: Any, action_type_id: Any, body: Any) -> bool:
        CALLER.set(user if isinstance(user, RigUser) else None)
        return getattr(action_type_id, "Identifier", None) not in self._ADMIN


class RigUserManager:
    """asyncua user manager: token-file holders (user name + token as password), listed X.509
    user certificates (DER), and anonymous sessions when ``anonymous`` is True."""

    def __init__(
        self,
        tokens: TokenStore | None,
        certificates: dict[bytes, Identity] | None = None,
        anonymous: bool = False,
    ) -> None:
        self.tokens = tokens or TokenStore()
        self.certificates = dict(certificates or {})
        self.anonymous = anonymous

    def get_user(
        self,
        iserver: Any,
        username: str | None = None,
        password: str | bytes | None = None,
        certificate: Any = None,
    ) -> RigUser | None:
        """The session's user, or None (the session is refused: Bad_UserAccessDenied).

        asyncua passes the secure channel's certificate with every token that is not an X.509
        one; `watch_x509` marks the activations that did send an X.509 user token, which get
        their listed identity or nothing (never the anonymous fallback)."""
        x509_token = _X509.get()
        _X509.set(False)
        if x509_token:
            who = self.certificates.get(bytes(certificate)) if certificate is not None else None
            return None if who is None else RigUser(role=UserRole.User, name=who.name,
                                                    identity=who)  # fmt: skip
        if username is not None or password is not None:
            if isinstance(password, bytes):
                password = password.decode("utf-8", errors="replace")
            who = self.tokens.authenticate(password)
            if who is None or who.name != username:
                return None
            return RigUser(role=UserRole.User, name=who.name, identity=who)
        if self.anonymous:
            return RigUser(role=UserRole.User, name="anonymous", identity=None)
        return None


def watch_x509(iserver: Any) -> None:
    """Make asyncua's X.509 user-token check mark the activation for `RigUserManager`."""
    verify = iserver.verify_x509_token

    def marked(*args: Any, **kw: Any) -> Any:
        cert = verify(*args, **kw)
        _X509.set(True)
        return cert

    iserver.verify_x509_token = marked


def may_call(user: RigUser | None, needed: str) -> bool:
    """True if ``user`` may call a method that needs role ``needed`` (viewer | operator)."""
    if user is None or user.identity is None:  # anonymous: read-only
        return False
    if needed == "viewer":
        return True
    return user.identity.role == Role.OPERATOR


def load_user_certificates(specs: list[tuple[str, str, Path]]) -> dict[bytes, Identity]:
    """(name, role, certificate file PEM|DER) -> {DER: Identity}; errors name the file."""
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import Encoding

    from jumboctl.errors import ParameterError

    out: dict[bytes, Identity] = {}
    for name, role, path in specs:
        if role not in ("viewer", "operator"):
            raise ParameterError("--user-cert", f"{name}:{role}", "NAME:viewer|operator:FILE")
        data = read_bytes_capped(path, 1 << 20)  # a certificate is a few kB
        try:
            cert = (x509.load_pem_x509_certificate(data) if b"-----BEGIN" in data
                    else x509.load_der_x509_certificate(data))  # fmt: skip
        except ValueError:
            why = "an X.509 certificate (PEM or DER)"
            raise ParameterError("--user-cert", str(path), why) from None
        out[cert.public_bytes(Encoding.DER)] = Identity(name, Role(role))
    return out


def _write_private(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` readable by the owner only (0600), atomically."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(tmp, 0o600)
    os.replace(tmp, path)


def server_certificate(
    pki: Path, app_uri: str, hosts: list[str], days: int = 3650
) -> tuple[Path, Path, bool]:
    """The server's certificate (DER) and private key (PEM) in ``pki``, made on first use.

    Returns (certificate path, key path, made now). A certificate whose application URI is not
    ``app_uri`` is replaced (the URI is the server's identity on the network)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import rsa
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    pki.mkdir(parents=True, exist_ok=True)
    cert_p, key_p = pki / "server_cert.der", pki / "server_key.pem"
    if cert_p.exists() and key_p.exists():
        cert = x509.load_der_x509_certificate(read_bytes_capped(cert_p, 1 << 20))
        try:
            san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
            uris = san.get_values_for_type(x509.UniformResourceIdentifier)
        except x509.ExtensionNotFound:
            uris = []
        if app_uri in uris:
            return cert_p, key_p, False
    key = rsa.generate_private_key(public_exponent=65537, key_size=2048)
    name = x509.Name([
        x509.NameAttribute(NameOID.COMMON_NAME, "jumboctl OPC UA server"),
        x509.NameAttribute(NameOID.ORGANIZATION_NAME, "jumboctl"),
    ])  # fmt: skip
    alt: list[x509.GeneralName] = [x509.UniformResourceIdentifier(app_uri)]
    for h in dict.fromkeys([*hosts, socket.gethostname(), "localhost"]):
        try:
            alt.append(x509.IPAddress(ipaddress.ip_address(h.strip("[]"))))
        except ValueError:
            alt.append(x509.DNSName(h))
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name).issuer_name(name).public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.SubjectAlternativeName(alt), critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(
            digital_signature=True, content_commitment=True, key_encipherment=True,
            data_encipherment=True, key_agreement=False, key_cert_sign=False, crl_sign=False,
            encipher_only=False, decipher_only=False), critical=True)
        .add_extension(x509.ExtendedKeyUsage(
            [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()),
                       critical=False)
        .sign(key, hashes.SHA256())
    )  # fmt: skip
    _write_private(key_p, key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.TraditionalOpenSSL,
        serialization.NoEncryption()))  # fmt: skip
    _write_private(cert_p, cert.public_bytes(serialization.Encoding.DER))
    return cert_p, key_p, True
