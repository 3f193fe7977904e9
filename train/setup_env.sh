#!/usr/bin/env bash
# Create (or reuse) the training virtual environment and install the pinned requirements
# from PyPI. Idempotent: if the venv exists and its recorded requirements hash matches
# train/requirements.txt and the packages import, nothing is installed.
#
# Usage: train/setup_env.sh            (venv at <repo>/.venv-train)
#        TVPR_TRAIN_VENV=/path train/setup_env.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
venv="${TVPR_TRAIN_VENV:-$repo/.venv-train}"
req="$here/requirements.txt"
python="${PYTHON:-python3}"

want_hash="$(sha256sum "$req" | cut -d' ' -f1)"
marker="$venv/.tvpr-requirements.sha256"

if [[ -x "$venv/bin/python" && -f "$marker" && "$(cat "$marker")" == "$want_hash" ]] \
   && "$venv/bin/python" -c "import torch, onnx, onnxruntime, numpy, PIL, pytest" 2>/dev/null; then
    echo "setup_env: $venv is up to date"
    exit 0
fi

if [[ ! -x "$venv/bin/python" ]]; then
    echo "setup_env: creating $venv"
    "$python" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check)
retry="$repo/scripts/retry"
"$retry" 4 "${pip[@]}" install -q --retries 10 --upgrade pip
# Download first, into a wheelhouse inside the venv, then install from it offline: a dropped
# connection costs one more try of the files not yet fetched, never the whole ~2.8 GB.
wheels="$venv/.wheelhouse"
echo "setup_env: fetching $(grep -cv '^#' "$req") pinned packages and their dependencies (torch pulls ~2.8 GB of wheels)"
"$retry" 5 "${pip[@]}" download -q --retries 10 --timeout 60 --resume-retries 10 \
    --only-binary=:all: -d "$wheels" -r "$req"
"${pip[@]}" install -q --no-index --find-links "$wheels" -r "$req"
rm -rf "$wheels"
"$venv/bin/python" -c "import torch, onnx, onnxruntime; print('setup_env: torch', torch.__version__, 'onnx', onnx.__version__, 'onnxruntime', onnxruntime.__version__)"
echo "$want_hash" > "$marker"
