#!/usr/bin/env bash
# Set up (first time only), then lint, check formatting and run the test suite.
# Extra arguments go to pytest (e.g. -k maze, -m "not slow").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
ruff check .
ruff format --check .
python -m pytest -n 2 --dist worksteal --durations=40 "$@"
