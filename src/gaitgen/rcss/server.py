"""Start rcssservermj headless, from its own venv, on free ports; stop it when done.

The server (`python -m rcsssmj`, the `rcssservermj` script) pins mujoco==3.5.0, so it runs from
.venv-rcss (scripts/rcss-server-env.sh) and never from gaitgen's venv. It is started as

    python -m rcsssmj --host 127.0.0.1 --aport P --mport M --sync --no-realtime --no-render

--sync: each cycle waits for every agent's answer (deterministic, no lost commands); --no-realtime:
as fast as the agents answer (one T1 driven by `agent.drive`: about 390 cycles, 7.8 simulated
seconds, per second); --no-render: no viewer window. It listens on two ports, agents (default 60000) and monitors (default 60001), so
both are picked free. It writes console.log into its working directory: a temporary one (or
`log_dir`), with its stdout and stderr in server.log there. It has no SIGTERM handler, so
terminate() ends it at once (SIGINT is its graceful stop); kill() follows if it does not.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from gaitgen.errors import UsageError

REPO = Path(__file__).resolve().parents[3]
DEFAULT_PYTHON = ".venv-rcss/bin/python"
STOP_WAIT_S = 5.0
LOOP_STARTED = "simulation update loop"  # its log line "Running a parallel simulation update loop."
FIRST_STEP_WAIT_S = 0.2


class RcssServerError(RuntimeError):
    """The server did not come up (it exited, or did not listen in time); the message quotes its output."""


@dataclass
class RcssServer:
    """A running server: where agents connect, and its output."""

    host: str
    port: int
    monitor_port: int
    process: subprocess.Popen[bytes]
    log: Path

    def output_tail(self, lines: int = 12) -> str:
        """The last lines of the server's stdout/stderr (its log lines and any traceback)."""
        try:
            text = self.log.read_text(errors="replace")
        except OSError:
            return "(no output)"
        return "\n".join(text.rstrip().splitlines()[-lines:]) or "(no output)"


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nobody listens on right now (the OS picks it)."""
    with socket.socket() as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def server_python(python: str | Path = DEFAULT_PYTHON) -> Path:
    """The server venv's interpreter (relative paths from the repository root); missing: a one-line UsageError."""
    path = Path(python)
    if not path.is_absolute():
        path = REPO / path
    if not path.is_file():
        raise UsageError(f"no rcssservermj interpreter at {path}: run scripts/rcss-server-env.sh")
    return path


@contextmanager
def spawn_server(
    port: int | None = None,
    python: str | Path = DEFAULT_PYTHON,
    *,
    monitor_port: int | None = None,
    host: str = "127.0.0.1",
    sequential: bool = False,
    rules: str | None = None,
    timeout: float = 60.0,
    log_dir: Path | None = None,
) -> Iterator[RcssServer]:
    """A headless sync-mode server for the `with` block, listening for agents on `port` (free if None).

    `sequential` runs its sequential loop (an agent's answer acts on the very next step, instead of
    one cycle later); `rules` is its --rules (ssim, ssim26, fifa; default ssim). Raises
    RcssServerError with the server's output if it exits or does not accept within `timeout` s.
    """
    interpreter = server_python(python)
    agent_port = port if port is not None else free_port(host)
    mon_port = monitor_port if monitor_port is not None else free_port(host)
    command = [str(interpreter), "-u", "-m", "rcsssmj", "--host", host, "--aport", str(agent_port),
               "--mport", str(mon_port), "--sync", "--no-realtime", "--no-render"]
    if sequential:
        command.append("--sequential")
    if rules is not None:
        command += ["--rules", rules]
    workdir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(prefix="rcssservermj-"))
    workdir.mkdir(parents=True, exist_ok=True)
    log = workdir / "server.log"
    with open(log, "wb") as out:
        process = subprocess.Popen(command, cwd=workdir, stdin=subprocess.DEVNULL, stdout=out,
                                   stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    server = RcssServer(host, agent_port, mon_port, process, log)
    try:
        _wait_listening(server, timeout)
        yield server
    finally:
        _stop(process)
        if log_dir is None:
            shutil.rmtree(workdir, ignore_errors=True)


def _wait_listening(server: RcssServer, timeout: float) -> None:
    """Until the agent port accepts and the simulation loop runs, plus `FIRST_STEP_WAIT_S`.

    rcsssmj 0.2.1 crashes its simulation thread (ValueError in audio_engine.a_forward: AudioData
    starts with origins of shape (0, 3), the first step makes them (3, 0)) if a robot joins before
    the first step, and an agent's init may arrive before it: the port listens before the world is
    compiled. So this waits for the loop's start line in its log; without agents the loop then
    steps thousands of times a second. The port probe sends nothing (the server drops it unjoined).
    """
    deadline = time.monotonic() + timeout
    listening = False
    while True:
        code = server.process.poll()
        if code is not None:
            raise RcssServerError(f"rcssservermj exited (code {code}) before it was ready on port {server.port}:\n"
                                  f"{server.output_tail()}")
        if not listening:
            try:
                with socket.create_connection((server.host, server.port), timeout=0.5):
                    listening = True
            except OSError:
                pass
        if listening and LOOP_STARTED in server.output_tail(lines=50):
            time.sleep(FIRST_STEP_WAIT_S)
            return
        if time.monotonic() > deadline:
            raise RcssServerError(f"rcssservermj was not ready on port {server.port} within {timeout:g} s:\n"
                                  f"{server.output_tail()}")
        time.sleep(0.05)


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is not None:
        return
    process.terminate()
    try:
        process.wait(STOP_WAIT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
