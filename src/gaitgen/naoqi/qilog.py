"""Keep libqi's log lines out of gaitgen's stdout, where --json must be the only output.

libqi's console log handler writes to the process's fd 1, and qi 3.1.5 offers no handler for
stderr (QI_DEFAULT_LOGHANDLER is stdout, logger, debugger or none; Python's qi.logging only sets
the level, context and filters). So:
- `quiet()`: qi's level SILENT unless QI_LOG_LEVEL asks for its lines (libqi reads it itself);
- `stdout_to_stderr()`: fd 1 is pointed at stderr and Python's sys.stdout at a copy of the real
  stdout, so whatever libqi prints (QI_LOG_LEVEL=info, say) lands on stderr.
"""

from __future__ import annotations

import io
import os
import sys


def quiet() -> None:
    """qi silent unless QI_LOG_LEVEL says otherwise (call before the first qi.Session)."""
    import qi

    if "QI_LOG_LEVEL" not in os.environ:
        qi.logging.setLevel(qi.logging.SILENT)


def stdout_to_stderr() -> None:
    """From now on fd 1 (libqi's log lines) goes to stderr; sys.stdout still reaches the real stdout.

    Nothing is done when sys.stdout is not fd 1 (a test's capture): there is no fd to share then."""
    try:
        if sys.stdout.fileno() != 1:
            return
    except (AttributeError, io.UnsupportedOperation, ValueError):
        return
    sys.stdout.flush()
    real = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = os.fdopen(real, "w", buffering=1, encoding=sys.stdout.encoding, errors=sys.stdout.errors)
