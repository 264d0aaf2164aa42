"""Who may do what: bearer tokens with roles, read from a token file that holds only the tokens' hashes.

A token file has one token per line, ``ROLE sha256:HEX`` (HEX: the SHA-256 of the token, 64 hex digits; ROLE
``read``, ``write`` or ``admin``), ``#`` comments and blank lines; ``hexcot token new ROLE`` prints a fresh token
and its line. Clients send ``Authorization: Bearer <token>``. The roles nest: ``read`` queries (routes, ranges,
lookups, listings), ``write`` also uploads terrains, adds robots and deletes its own, ``admin`` also deletes
anyone's. A token is compared by its hash in constant time and never logged or echoed; the service knows a
client by its :attr:`Principal.id` (a short prefix of the hash), which is what a terrain's or robot's owner is.

Without a token file everyone may read; anonymous writes are allowed when the service listens on loopback only
(a developer's machine), or with ``--allow-anonymous-writes``; otherwise writes answer 403 saying how to enable
them (docs/security.md).
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import re
import secrets
from dataclasses import dataclass
from pathlib import Path

from .errors import SettingsError

ROLES = ("read", "write", "admin")
"""The roles, each allowed what the ones before it are."""
_LINE = re.compile(r"^(read|write|admin)\s+sha256:([0-9a-f]{64})$")


@dataclass(frozen=True)
class Principal:
    """Who sent a request: ``role`` (None: no valid token was sent), ``id`` (the token's hash prefix, or
    ``"anonymous"``) and ``client`` (the peer address), for ownership and rate limits."""

    role: str | None
    id: str
    client: str = ""

    def may(self, role: str) -> bool:
        """Whether this principal holds ``role`` or one above it (read < write < admin)."""
        return self.role is not None and ROLES.index(self.role) >= ROLES.index(role)

    @property
    def owner_id(self) -> str | None:
        """What a terrain's or robot's owner is recorded as: the token's id, None for an anonymous client."""
        return self.id if self.id != "anonymous" else None

    @property
    def limit_key(self) -> str:
        """The rate limits' client: the token, else the address."""
        return f"token:{self.id}" if self.role is not None and self.id != "anonymous" else f"addr:{self.client}"


ANONYMOUS = Principal(None, "anonymous")


def token_hash(token: str) -> str:
    """The SHA-256 of a token (hex), as a token file stores it."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token(role: str) -> tuple[str, str]:
    """A fresh random token (256 bits, URL-safe) and its token-file line."""
    if role not in ROLES:
        raise SettingsError(f"'role' must be one of {list(ROLES)}: {role!r}")
    token = secrets.token_urlsafe(32)
    return token, f"{role} sha256:{token_hash(token)}"


@dataclass(frozen=True)
class TokenFile:
    """The parsed token file: hash -> role."""

    path: Path | None
    roles: dict

    @classmethod
    def load(cls, path) -> TokenFile:
        """Parse a token file; SettingsError naming the file and the line number on any malformed line."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SettingsError(f"token file {path}: cannot read it ({exc})") from None
        roles: dict[str, str] = {}
        for n, raw in enumerate(text.splitlines(), 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            m = _LINE.match(line)
            if not m:
                raise SettingsError(
                    f"token file {path}, line {n}: expected 'ROLE sha256:HEX' (ROLE one of {list(ROLES)}, HEX the "
                    "token's SHA-256 in 64 lower-case hex digits; 'hexcot token new ROLE' prints one)"
                )
            roles[m.group(2)] = m.group(1)
        if not roles:
            raise SettingsError(f"token file {path}: no tokens in it")
        return cls(path, roles)

    def role_of(self, token: str) -> tuple[str | None, str]:
        """(role or None, hash) of a presented token; constant-time over the known hashes."""
        h = token_hash(token)
        found = None
        for known, role in self.roles.items():
            if hmac.compare_digest(known, h):
                found = role
        return found, h


def is_loopback(host: str) -> bool:
    """The address serves this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class AccessPolicy:
    """The service's access rule: a token file (or None), and whether anonymous clients may write."""

    tokens: TokenFile | None = None
    anonymous_writes: bool = True

    def principal(self, authorization: str | None, client: str) -> tuple[Principal, str | None]:
        """(who, problem): the principal of a request's Authorization header, and a 401 message when a token was
        sent but is malformed or unknown (a request without one is anonymous)."""
        if not authorization:
            role = None if self.tokens is not None else ("write" if self.anonymous_writes else "read")
            return Principal(role, "anonymous", client), None
        scheme, _, token = authorization.partition(" ")
        token = token.strip()
        if scheme.lower() != "bearer" or not token:
            return Principal(None, "anonymous", client), "the Authorization header must be 'Bearer <token>'"
        if self.tokens is None:
            return Principal(None, "anonymous", client), "this service has no tokens (it runs without a token file)"
        role, h = self.tokens.role_of(token)
        if role is None:
            return Principal(None, "anonymous", client), "unknown token"
        return Principal(role, h[:16], client), None

    def refusal(self, who: Principal, needed: str) -> tuple[int, str] | None:
        """(status, message) when ``who`` may not do what needs role ``needed``, else None."""
        if who.may(needed):
            return None
        if self.tokens is not None:
            if who.role is None:
                return 401, f"this needs a token with the '{needed}' role: send 'Authorization: Bearer <token>'"
            return 403, f"this needs the '{needed}' role; the token sent has '{who.role}'"
        return 403, (
            "writes are off: the service listens beyond loopback without a token file; start it with "
            "--token-file FILE (tokens from 'hexcot token new write') or --allow-anonymous-writes"
        )
