"""Who may connect: the user manager (hashed passwords, trusted user certificates), the
identity tokens and message security policies from the configuration, and the session's user
handed to the A&C methods (asyncua calls a method without its session, so the session puts
its user in a context variable for the call).
"""

from __future__ import annotations

import contextvars
import logging
import socket
from pathlib import Path
from typing import Any

from asyncua import Server, ua
from asyncua.crypto import uacrypto
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from asyncua.crypto.permission_rules import User, UserRole
from asyncua.server.internal_server import InternalServer
from asyncua.server.internal_session import InternalSession
from asyncua.server.user_managers import UserManager
from cryptography.x509.oid import ExtendedKeyUsageOID

from .config import OpcUaConfig, SecurityConfig
from .errors import ConfigError
from .passwords import verify_password

__all__ = ["SealUserManager", "SealInternalServer", "current_user", "configure_security",
           "ANONYMOUS_NAME"]

_log = logging.getLogger("seal_monitor.opcua")
#: Operator name the node records for an anonymous session (when anonymous is allowed).
ANONYMOUS_NAME = "opcua-anonymous"
_CURRENT_USER: contextvars.ContextVar[User | None] = contextvars.ContextVar(
    "seal_monitor_opcua_user", default=None)


def current_user() -> User | None:
    """The user of the session whose method call is running (None outside a call)."""
    return _CURRENT_USER.get()


class _UserSession(InternalSession):
    """An asyncua session that makes its user known to the methods it calls."""

    async def call(self, params: list[ua.CallMethodRequest]) -> list[ua.CallMethodResult]:
        token = _CURRENT_USER.set(self.user)
        try:
            return await super().call(params)
        finally:
            _CURRENT_USER.reset(token)


class SealInternalServer(InternalServer):
    """asyncua's internal server with sessions that pass their user to method calls, and
    ConditionRefresh bound (the Refresh events get severity 1)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.bind_condition_methods = 1

    def create_session(self, name: str, user: User = User(role=UserRole.Anonymous),  # noqa: B008
                       external: bool = False) -> InternalSession:
        return _UserSession(self, self.aspace, self.subscription_service, name, user=user,
                            external=external)


class SealUserManager(UserManager):
    """Checks a user name and password against the configured salted hashes, or a client
    certificate against the configured user certificates; anonymous only when allowed."""

    def __init__(self, sec: SecurityConfig, cert_ders: dict[str, bytes]) -> None:
        self._sec = sec
        self._users = {u.name: u for u in sec.users}
        self._certs = cert_ders
        #: name -> may acknowledge / shelve
        self.may_act: dict[str, bool] = {u.name: u.can_acknowledge for u in sec.users}
        self.may_act.update({u.name: u.can_acknowledge for u in sec.certificate_users})
        self.refused = 0

    def get_user(self, iserver: Any, username: str | None = None,
                 password: str | None = None, certificate: Any = None) -> User | None:
        """The session's user, or None (refused: BadUserAccessDenied)."""
        if username is not None:
            entry = self._users.get(username)
            if entry is not None and password is not None and verify_password(
                    password, entry.password_hash):
                return User(role=UserRole.User, name=entry.name)
            self.refused += 1
            _log.warning("OPC UA login refused for user %r", username)
            return None
        if certificate is not None:
            der = certificate if isinstance(certificate, bytes) else \
                uacrypto.der_from_x509(certificate)
            for name, trusted in self._certs.items():
                if der == trusted:
                    return User(role=UserRole.User, name=name)
            self.refused += 1
            _log.warning("OPC UA login refused for an untrusted user certificate")
            return None
        if self._sec.allow_anonymous:
            return User(role=UserRole.User, name=ANONYMOUS_NAME)
        self.refused += 1
        return None


async def _server_certificate(cfg: OpcUaConfig) -> None:
    sec = cfg.security
    if not (sec.generate_certificate and sec.certificate and sec.private_key):
        return
    if sec.certificate.is_file() and sec.private_key.is_file():
        return
    sec.certificate.parent.mkdir(parents=True, exist_ok=True)
    sec.private_key.parent.mkdir(parents=True, exist_ok=True)
    await setup_self_signed_certificate(
        Path(sec.private_key), Path(sec.certificate), cfg.namespace_uri,
        cfg.host or socket.gethostname(), [ExtendedKeyUsageOID.SERVER_AUTH],
        {"commonName": cfg.server_name, "organizationName": "seal_monitor"})
    _log.warning("generated a self-signed server certificate %s", sec.certificate)


async def configure_security(server: Server, cfg: OpcUaConfig) -> SealUserManager:
    """Identity tokens, policies, certificate and user manager of ``server`` (before
    ``server.init``'s endpoints are set up, i.e. before ``start``)."""
    sec = cfg.security
    await _server_certificate(cfg)
    if sec.certificate is not None and sec.private_key is not None:
        try:
            await server.load_certificate(str(sec.certificate))
            await server.load_private_key(str(sec.private_key))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"opcua.security: cannot load the server certificate or key: "
                              f"{exc}") from None
    cert_ders: dict[str, bytes] = {}
    for u in sec.certificate_users:
        try:
            cert_ders[u.name] = uacrypto.der_from_x509(
                await uacrypto.load_certificate(str(u.certificate)))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"opcua.security.certificate_users: {u.certificate}: {exc}"
                              ) from None
    server.set_security_policy([getattr(ua.SecurityPolicyType, "NoSecurity" if p == "None"
                                        else p) for p in sec.policies])
    tokens: list[type] = []
    if sec.allow_anonymous:
        tokens.append(ua.AnonymousIdentityToken)
    if sec.users:
        tokens.append(ua.UserNameIdentityToken)
    if sec.certificate_users:
        tokens.append(ua.X509IdentityToken)
    server.set_identity_tokens(tokens)
    manager = SealUserManager(sec, cert_ders)
    server.iserver.set_user_manager(manager)
    if sec.users and server.iserver.certificate is None:
        _log.warning("no server certificate: passwords cross the (loopback) connection "
                     "unencrypted; configure certificate/private_key for a SignAndEncrypt "
                     "policy")
    return manager
