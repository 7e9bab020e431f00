#!/usr/bin/env bash
# Install everything (LIGGGHTS, chromium, the venv) and run the whole test suite and the linter.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
.venv/bin/ruff check collisio tests benchmarks examples scripts
# LIGGGHTS tests never skip under CI=true (tests/conftest.py enforces it).
exec .venv/bin/python -m pytest -q -p no:cacheprovider "$@"
