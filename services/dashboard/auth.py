"""Who may watch and who may steer: a password (or token) per role from the settings, sessions that expire, and
failed logins limited per client address. No state leaves the process: a restart logs everybody out."""

from __future__ import annotations

import enum
import hmac
import secrets
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

MIN_SECRET_CHARS = 8


class Role(enum.Enum):
    VIEWER = "viewer"  # watches
    OPERATOR = "operator"  # watches and sends commands


class LoginRefused(Exception):
    """A login that failed; `retry_after_s` is set when the client is locked out for too many failures."""

    def __init__(self, message: str, retry_after_s: float | None = None) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


def check_secret(secret: str, role: str) -> str:
    """A role's password as the settings give it: never empty (there is no default one), never short."""
    if len(secret) < MIN_SECRET_CHARS:
        raise ValueError(
            f"the {role} password must be set, at least {MIN_SECRET_CHARS} characters (there is no default one)"
        )
    return secret


def check_distinct(operator_secret: str, viewer_secret: str) -> None:
    if viewer_secret and hmac.compare_digest(viewer_secret.encode(), operator_secret.encode()):
        raise ValueError("the viewer and operator passwords must differ")


@dataclass
class Session:
    role: Role
    expires_s: float


@dataclass
class Auth:
    """Logins against the role secrets (the viewer's may be empty: no viewer logins), sessions by random token."""

    operator_secret: str
    viewer_secret: str = ""
    session_ttl_s: float = 8 * 3600.0
    max_failures: int = 5  # per client within failure_window_s; then refused until the oldest failure ages out
    failure_window_s: float = 60.0
    clock: Callable[[], float] = time.monotonic
    _sessions: dict[str, Session] = field(default_factory=dict)
    _failures: dict[str, deque[float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_secret(self.operator_secret, "operator")
        if self.viewer_secret:
            check_secret(self.viewer_secret, "viewer")
        check_distinct(self.operator_secret, self.viewer_secret)

    def _role_of(self, secret: str) -> Role | None:
        # Both compared, in constant time, whichever matches: the timing says nothing about which role was close.
        operator = hmac.compare_digest(secret.encode(), self.operator_secret.encode())
        viewer = bool(self.viewer_secret) and hmac.compare_digest(secret.encode(), self.viewer_secret.encode())
        return Role.OPERATOR if operator else Role.VIEWER if viewer else None

    def _recent_failures(self, client: str, now: float) -> deque[float]:
        failures = self._failures.setdefault(client, deque())
        while failures and failures[0] <= now - self.failure_window_s:
            failures.popleft()
        return failures

    def login(self, secret: str, client: str) -> tuple[str, Session]:
        """A new session's token for the secret's role; LoginRefused for a wrong secret or a locked-out client."""
        now = self.clock()
        failures = self._recent_failures(client, now)
        if len(failures) >= self.max_failures:
            retry = failures[0] + self.failure_window_s - now
            raise LoginRefused(f"too many failed logins from {client}: try again in {retry:.0f} s", retry)
        role = self._role_of(secret)
        if role is None:
            failures.append(now)
            raise LoginRefused("wrong password")
        failures.clear()
        self._expire(now)
        token = secrets.token_urlsafe(32)
        session = Session(role, now + self.session_ttl_s)
        self._sessions[token] = session
        return token, session

    def session(self, token: str | None) -> Session | None:
        """The live session a token names, None for none or an expired one (which is forgotten)."""
        if not token:
            return None
        session = self._sessions.get(token)
        if session is not None and session.expires_s <= self.clock():
            del self._sessions[token]
            return None
        return session

    def logout(self, token: str | None) -> None:
        if token:
            self._sessions.pop(token, None)

    def _expire(self, now: float) -> None:
        for token in [t for t, s in self._sessions.items() if s.expires_s <= now]:
            del self._sessions[token]
