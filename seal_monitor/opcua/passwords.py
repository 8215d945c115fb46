"""Password hashes for the OPC UA users: never a plain password in a configuration file.

Format (one string, ``$``-separated, base64 without padding for salt and hash):

- ``scrypt$N$r$p$SALT$HASH`` (default; :func:`hashlib.scrypt`, N = 2**14, r = 8, p = 1,
  16-byte random salt, 32-byte hash),
- ``pbkdf2_sha256$ITERATIONS$SALT$HASH`` (:func:`hashlib.pbkdf2_hmac`, for sites whose policy
  names PBKDF2; 600000 iterations by default).

``seal-monitor opcua --hash-password`` prints a hash for the configuration file.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import secrets

from .errors import ConfigError

__all__ = ["hash_password", "verify_password", "check_hash_format"]

_SCRYPT_N, _SCRYPT_R, _SCRYPT_P = 2**14, 8, 1
_PBKDF2_ITERATIONS = 600_000
_HASH_BYTES = 32
_SALT_BYTES = 16


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii").rstrip("=")


def _unb64(text: str) -> bytes:
    return base64.b64decode(text + "=" * (-len(text) % 4), validate=True)


def hash_password(password: str, scheme: str = "scrypt") -> str:
    """A salted hash of ``password`` for the configuration file (``scrypt`` or
    ``pbkdf2_sha256``)."""
    if not password:
        raise ConfigError("an empty password cannot be hashed")
    salt = secrets.token_bytes(_SALT_BYTES)
    pw = password.encode("utf-8")
    if scheme == "scrypt":
        digest = hashlib.scrypt(pw, salt=salt, n=_SCRYPT_N, r=_SCRYPT_R, p=_SCRYPT_P,
                                dklen=_HASH_BYTES)
        return f"scrypt${_SCRYPT_N}${_SCRYPT_R}${_SCRYPT_P}${_b64(salt)}${_b64(digest)}"
    if scheme == "pbkdf2_sha256":
        digest = hashlib.pbkdf2_hmac("sha256", pw, salt, _PBKDF2_ITERATIONS, _HASH_BYTES)
        return f"pbkdf2_sha256${_PBKDF2_ITERATIONS}${_b64(salt)}${_b64(digest)}"
    raise ConfigError(f"unknown password hash scheme {scheme!r} (scrypt, pbkdf2_sha256)")


def _parse(hashed: str) -> tuple[str, tuple[int, ...], bytes, bytes]:
    parts = hashed.split("$")
    try:
        if parts[0] == "scrypt" and len(parts) == 6:
            n, r, p = (int(x) for x in parts[1:4])
            if n < 2**10 or n & (n - 1) or not 1 <= r <= 64 or not 1 <= p <= 16:
                raise ValueError("scrypt parameters out of range")
            return "scrypt", (n, r, p), _unb64(parts[4]), _unb64(parts[5])
        if parts[0] == "pbkdf2_sha256" and len(parts) == 4:
            it = int(parts[1])
            if it < 100_000:
                raise ValueError("fewer than 100000 PBKDF2 iterations")
            return "pbkdf2_sha256", (it,), _unb64(parts[2]), _unb64(parts[3])
    except ValueError as exc:  # int() or base64
        raise ConfigError(f"malformed password hash: {exc}") from None
    raise ConfigError("a password hash is 'scrypt$N$r$p$salt$hash' or "
                      "'pbkdf2_sha256$iterations$salt$hash' (seal-monitor opcua "
                      "--hash-password makes one); plain passwords are not accepted")


def check_hash_format(hashed: str) -> None:
    """ConfigError unless ``hashed`` is a well-formed hash of a supported scheme."""
    _, _, salt, digest = _parse(hashed)
    if len(salt) < 8 or len(digest) < 16:
        raise ConfigError("password hash: salt of at least 8 bytes and hash of at least 16")


def verify_password(password: str, hashed: str) -> bool:
    """True when ``password`` matches ``hashed`` (constant-time comparison)."""
    scheme, params, salt, digest = _parse(hashed)
    pw = password.encode("utf-8")
    if scheme == "scrypt":
        n, r, p = params
        got = hashlib.scrypt(pw, salt=salt, n=n, r=r, p=p, maxmem=256 * n * r * p + 2**20,
                             dklen=len(digest))
    else:
        got = hashlib.pbkdf2_hmac("sha256", pw, salt, params[0], len(digest))
    return hmac.compare_digest(got, digest)
