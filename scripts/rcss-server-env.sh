#!/usr/bin/env bash
# Set up (or reuse) .venv-rcss at the repository root: RoboCup 3D's MuJoCo soccer server (rcssservermj, pip
# package rcsssmj) with its own dependencies. rcsssmj pins mujoco==3.5.0, which must not replace the mujoco
# 4.1.0 of .venv, so the server runs from its own interpreter (`gaitgen rcss-agent --spawn`, tests/test_rcss*.py).
# (.venv gets rcsssmj without dependencies from scripts/bootstrap.sh: gaitgen only reads its robot files.)
# Safe to run again: skipped when its stamp says it is done.
set -euo pipefail
cd "$(dirname "$0")/.."

rcss_version=0.2.1
python=${PYTHON:-$(command -v python3.11 || command -v python3)}

stamp=.venv-rcss/.rcsssmj-$rcss_version-installed
if [ ! -f "$stamp" ]; then
  if [ ! -x .venv-rcss/bin/python ]; then
    echo "rcss-server-env: creating .venv-rcss with $python" >&2
    "$python" -m venv .venv-rcss
  fi
  echo "rcss-server-env: installing rcsssmj==$rcss_version (and mujoco==3.5.0) into .venv-rcss" >&2
  .venv-rcss/bin/python -m pip install -q --disable-pip-version-check --upgrade pip 2>/dev/null || true
  .venv-rcss/bin/python -m pip install -q --disable-pip-version-check "rcsssmj==$rcss_version"
  .venv-rcss/bin/python -c "import mujoco, rcsssmj.games.soccer.server.soccer_server" >/dev/null
  touch "$stamp"
fi
