#!/usr/bin/env bash
# Set up (or reuse) what gaitgen needs for RoboCup 3D's MuJoCo soccer server (rcssservermj, pip package rcsssmj):
#   1. .venv-rcss at the repository root: the server with its own dependencies. rcsssmj pins mujoco==3.5.0,
#      which must not replace the mujoco 4.1.0 of .venv, so the server runs from its own interpreter.
#   2. rcsssmj in .venv WITHOUT dependencies: gaitgen only reads the robot files (robot.xml, meshes) from it.
# Safe to run again: each part is skipped when its stamp (or the installed version) says it is done.
set -euo pipefail
cd "$(dirname "$0")/.."

rcss_version=0.2.1
python=${PYTHON:-$(command -v python3.11 || command -v python3)}

# 1. the server's own virtual environment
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

# 2. the robot files in the main venv (no dependencies: keeps .venv's mujoco)
if [ -x .venv/bin/python ]; then
  have=$(.venv/bin/python -m pip show rcsssmj 2>/dev/null | sed -n 's/^Version: //p')
  if [ "$have" != "$rcss_version" ]; then
    echo "rcss-server-env: installing rcsssmj==$rcss_version into .venv (--no-deps)" >&2
    .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps "rcsssmj==$rcss_version"
  fi
else
  echo "rcss-server-env: no .venv yet (run scripts/bootstrap.sh); skipped rcsssmj in .venv" >&2
fi
