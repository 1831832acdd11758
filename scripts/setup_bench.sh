#!/usr/bin/env bash
# Optional: the PyTorch reference of `make bench-train` in its own environment, .venv-bench
# (torch is large and only the training benchmark uses it; `make test` does not).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv-bench/bin/python ] || ! .venv-bench/bin/python -c "import torch" 2>/dev/null; then
  echo "[setup-bench] installing torch into .venv-bench (a large download)"
  python3 -m venv .venv-bench
  .venv-bench/bin/pip install --quiet --disable-pip-version-check -r python/bench/requirements-torch.txt
fi
