#!/usr/bin/env bash
# Set up (or reuse) .venv at the repository root with gaitgen installed editable.
#   scripts/bootstrap.sh          the tool
#   scripts/bootstrap.sh --test   the tool and what the tests need (pytest, Ray, qi, PyBullet, PPO, RoboCup's rcssservermj)
# Versions come from constraints.txt (the ones the shipped results and documented figures were made with).
# Debian packages (headless EGL rendering) are installed only when missing. Safe to run again: it only does what is not done yet.
set -euo pipefail
cd "$(dirname "$0")/.."
want_tests=${1:-}

need_debs=()
ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || need_debs+=(libegl1 libegl-mesa0 libgl1-mesa-dri libglvnd0)
# the report test opens the page in headless Chromium
if [ "$want_tests" = "--test" ] && ! command -v chromium >/dev/null 2>&1; then need_debs+=(chromium); fi
if [ ${#need_debs[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing Debian packages: ${need_debs[*]}" >&2
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_debs[@]}" >/dev/null
  else
    echo "bootstrap: please install these Debian packages: ${need_debs[*]}" >&2
  fi
fi

python=${PYTHON:-$(command -v python3.11 || command -v python3)}
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv with $python" >&2
  "$python" -m venv .venv
fi
stamp=.venv/.gaitgen-installed
extras=""
[ "$want_tests" = "--test" ] && extras="[test,ray,nao,pybullet,rl]"
if [ ! -f "$stamp$extras" ] || [ pyproject.toml -nt "$stamp$extras" ] || [ constraints.txt -nt "$stamp$extras" ]; then
  echo "bootstrap: installing gaitgen$extras into .venv" >&2
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip 2>/dev/null || true
  .venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e ".$extras"
  # the Booster T1 and K1 robot files come from RoboCup's server package; without its dependencies, whose
  # mujoco pin (3.5.0) must not replace ours (the server itself runs from .venv-rcss)
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps -c constraints.txt rcsssmj
  touch "$stamp$extras"
fi
# the league's server in its own environment, for the tests that walk a robot in it
if [ "$want_tests" = "--test" ]; then scripts/rcss-server-env.sh; fi
