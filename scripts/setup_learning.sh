#!/usr/bin/env bash
# Idempotent install of the learning libraries (lerobot, robomimic, torch CPU) into their own venv,
# .venv-learn, outside the project's .venv: the dataset-export tests load `anyteleop export`'s
# output with them (test/test_learning_export.py calls this script).
#
#   bash scripts/setup_learning.sh        -> prints the venv's python on its last line
#
# The packages are the pinned list of requirements-learn.txt, installed with --no-deps (see there);
# lerobot 0.3.3 (LeRobot codebase v2.1) goes into .venv-learn/lerobot-0.3 (requirements-learn-v21.txt),
# used with PYTHONPATH=.venv-learn/lerobot-0.3. Exit code 3: no torch CPU wheel on this machine.
# A stamp (hash of that file) under .venv-learn/.stamp skips the install when nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV=${LEARN_VENV:-$ROOT/.venv-learn}
REQ="$ROOT/requirements-learn.txt"
PY=${PYTHON:-python3.11}
say() { printf '[setup_learning] %s\n' "$*" >&2; }

# one pip install at a time (shares the lock of scripts/setup.sh)
exec 9>"$ROOT/.setup.lock"
flock 9

REQ_V21="$ROOT/requirements-learn-v21.txt"
h=$(cat "$REQ" "$REQ_V21" "$0" | sha256sum | cut -c1-16)   # the pins and this installer
if [ -x "$VENV/bin/python" ] && [ -f "$VENV/.stamp" ] && [ "$(cat "$VENV/.stamp")" = "$h" ]; then
  echo "$VENV/bin/python"; exit 0
fi
command -v "$PY" >/dev/null || PY=python3
rm -rf "$VENV"
say "creating $VENV with $($PY --version) and installing requirements-learn.txt (first run: 1-4 minutes)"
"$PY" -m venv "$VENV"
links=()
torch_wheel=""
for d in /opt/wheels /opt/pypi-more/files; do
  [ -d "$d" ] || continue
  links+=(--find-links "$d")
  for w in "$d"/torch-2.13.0+cpu-*.whl; do [ -f "$w" ] && torch_wheel=$w; done
done
if [ -z "$torch_wheel" ]; then
  rm -rf "$VENV"
  say "no torch 2.13.0+cpu wheel here (looked in /opt/wheels, /opt/pypi-more/files); PyPI has only the CUDA build"
  say "(~2.5 GB with its nvidia-* wheels), which this installer does not take"
  exit 3
fi
out=$("$VENV/bin/python" -m pip --disable-pip-version-check -q install --no-deps "${links[@]}" -r "$REQ" 2>&1) || {
  printf '%s\n' "$out" | grep -v -e "is ignored: it is neither" -e '^$' >&2
  say "pip install failed"; exit 1; }
out=$("$VENV/bin/python" -m pip --disable-pip-version-check -q install --no-deps --target "$VENV/lerobot-0.3" \
  -r "$REQ_V21" 2>&1) || {
  printf '%s\n' "$out" | grep -v -e "is ignored: it is neither" -e '^$' >&2
  say "pip install of requirements-learn-v21.txt failed"; exit 1; }
check="import sys; sys.path.insert(0, 'test'); import learning_load; learning_load.torchvision_without_ops()
import lerobot.datasets.lerobot_dataset, robomimic.utils.file_utils, robomimic.utils.dataset"
"$VENV/bin/python" -c "$check" >/dev/null && PYTHONPATH="$VENV/lerobot-0.3" "$VENV/bin/python" -c "$check" >/dev/null \
  || { say "the learning libraries failed to import"; exit 1; }
printf '%s' "$h" > "$VENV/.stamp"
echo "$VENV/bin/python"
