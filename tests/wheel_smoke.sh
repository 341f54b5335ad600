#!/usr/bin/env bash
# Run from a folder outside the source tree with the bin/ of a venv that has only the emmd wheel installed.
set -euo pipefail
BIN="$1"
"$BIN/emmd" --version
"$BIN/emmd" plan bunny --horizon 30 --max-iter 30 -q -o bunny.csv
printf 'domain: {mesh: bunny}\nhorizon: 20\n' > spec.yaml
"$BIN/emmd" plan --spec spec.yaml --max-iter 20 -q --json > spec.json
"$BIN/emmd" plan --spec panda_box --robot panda --horizon 10 --samples 300 --max-iter 10 -q -o panda.npz
"$BIN/emmd" evaluate panda.npz --spec panda_box --count 300 --json > panda_eval.json
"$BIN/emmd" plan bunny --horizon 30 --max-iter 30 -q -o - | "$BIN/emmd" evaluate - bunny --json > eval.json
"$BIN/python" -c "import json; m = json.load(open('eval.json')); assert m['horizon'] == 30, m; print('evaluate from a pipe:', m['mmd2'])"
if "$BIN/python" -c "import kernels" 2>/dev/null; then
    echo "a top-level module 'kernels' is installed; it must live in emmd_cli.kernels" >&2
    exit 1
fi
echo "wheel smoke test passed"
