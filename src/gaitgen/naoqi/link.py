"""A client session to a Nao's NAOqi (or naoqi-sim) with a deadline on every call.

Every call goes out with `_async=True` and waits at most `timeout` seconds (plus what a blocking
call takes by design), so a hung robot (its calls never finish) or a lost one (the socket closes)
raises `RobotLost`, and the CLI exits 1 with its message. A call the robot refuses (a NAOqi
exception, a RuntimeError at the client) raises `RobotRefused` with NAOqi's text. Nothing
listening at the URL is a one-line `UsageError`: nothing has moved, and the URL is what to fix.
"""

from __future__ import annotations

from typing import Any

import qi

from gaitgen.errors import UsageError
from gaitgen.naoqi.qilog import quiet

_LOST = ("Socket is not connected", "Session closed", "Session not connected", "disconnected")


class RobotLost(Exception):
    """The robot stopped answering (hung) or the connection was lost."""


class RobotRefused(Exception):
    """The robot answered the call with an error."""


class QiLink:
    def __init__(self, url: str, timeout: float) -> None:
        quiet()
        self.url, self.timeout = url, timeout
        self.session = qi.Session()
        try:
            self.session.connect(url, _async=True).value(self._ms(0.0))
        except RuntimeError as error:
            text = _first_line(error)
            if "timeout" in text.lower():
                raise RobotLost(f"the robot at {url} did not answer within {timeout:g} s (connect)") from None
            raise UsageError(f"cannot connect to {url}: {text}") from None
        self.motion = self._service("ALMotion")
        self.memory = self._service("ALMemory")

    def _ms(self, extra_s: float) -> int:
        return int(round((self.timeout + extra_s) * 1000))

    def _service(self, name: str) -> Any:
        try:
            return self.session.service(name, _async=True).value(self._ms(0.0))
        except RuntimeError as error:
            text = _first_line(error)
            if "timeout" in text.lower() or any(s in text for s in _LOST):
                raise RobotLost(f"the robot at {self.url} did not give its {name} service: {text}") from None
            raise UsageError(f"the robot at {self.url} has no {name} service ({text})") from None

    def send(self, proxy: Any, method: str, *args: Any) -> Any:
        """Start a call; returns its future (wait on it with `wait`)."""
        try:
            return getattr(proxy, method)(*args, _async=True)
        except RuntimeError as error:
            raise self._translate(method, error) from None

    def wait(self, future: Any, method: str, extra_s: float = 0.0) -> Any:
        try:
            return future.value(self._ms(extra_s))
        except RuntimeError as error:
            raise self._translate(method, error, extra_s) from None

    def call(self, proxy: Any, method: str, *args: Any, extra_s: float = 0.0) -> Any:
        """A call that waits for its answer: at most timeout + extra_s (the call's own duration)."""
        return self.wait(self.send(proxy, method, *args), method, extra_s)

    def close(self) -> None:
        try:
            self.session.close()
        except RuntimeError:
            pass

    def _translate(self, method: str, error: RuntimeError, extra_s: float = 0.0) -> Exception:
        text = _first_line(error)
        if text.lower().startswith("future timeout"):
            return RobotLost(f"the robot at {self.url} did not answer {method} within {self.timeout + extra_s:g} s")
        if any(s in text for s in _LOST):
            return RobotLost(f"lost the connection to the robot at {self.url} during {method} ({text})")
        return RobotRefused(text)


def _first_line(error: Exception) -> str:
    """The error's text on one line (NAOqi's messages span lines: "ALMotion::setAngles\n\t...")."""
    return " ".join(str(error).split()) or type(error).__name__
