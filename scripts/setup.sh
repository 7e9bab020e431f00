#!/usr/bin/env bash
# Install everything collisio needs on a fresh Debian machine with Python 3.11:
# LIGGGHTS 3.8 (Debian package), a virtual environment in .venv, and collisio itself.
#   bash scripts/setup.sh          # runtime + benchmark peers
#   bash scripts/setup.sh --test   # also what the test suite needs (chromium for the report test)
set -euo pipefail
cd "$(dirname "$0")/.."

want_test=0
[[ "${1:-}" == "--test" ]] && want_test=1

SUDO=""
if [[ "$(id -u)" -ne 0 ]]; then SUDO="sudo"; fi

pkgs=()
command -v liggghts >/dev/null 2>&1 || pkgs+=(liggghts)
python3 -c "import ensurepip, venv" >/dev/null 2>&1 || pkgs+=(python3-venv python3-pip)
if [[ $want_test -eq 1 ]]; then
  command -v chromium >/dev/null 2>&1 || pkgs+=(chromium)
fi
if [[ ${#pkgs[@]} -gt 0 ]]; then
  echo "setup: apt-get install ${pkgs[*]}" >&2
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${pkgs[@]}"
fi

if [[ ! -x .venv/bin/python ]]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
if [[ $want_test -eq 1 ]]; then
  .venv/bin/python -m pip install -q -e ".[test,bench]"
else
  .venv/bin/python -m pip install -q -e ".[bench]"
fi
# An editable install leaves collisio's bytecode to the first import, which never writes
# it when PYTHONDONTWRITEBYTECODE is set: compile it now, as pip does for a regular install.
.venv/bin/python -m compileall -q collisio
echo "setup: done ($(.venv/bin/collisio --version), LIGGGHTS at $(command -v liggghts))" >&2
