#!/usr/bin/env bash
# The README's results on a one-GPU machine with the image's own PyTorch (no registry access there):
# wheels of POT/jsonschema carried in .devwheels, the package from the working tree via PYTHONPATH.
#   bash scripts/gpu_experiments.sh OUT_DIR
set -euo pipefail
out=${1:?usage: gpu_experiments.sh OUT_DIR}
mkdir -p "$out"
pip install -q --no-index --no-deps .devwheels/*.whl 2>&1 | tail -2 || true
export PYTHONPATH=$PWD/src
python -c "import torch, torch_geometric, ot, jsonschema; print(torch.__version__, torch.cuda.get_device_name(0))"
nproc
work=/tmp/experiments
time python scripts/experiments.py --out "$work" --buildings 1000 --seeds 0 1 2 \
  --variants base ont ont-data res conv --device cuda --workers 15 --epochs 40 > "$out/experiments.log" 2>&1 \
  || { tail -50 "$out/experiments.log"; exit 1; }
tail -30 "$out/experiments.log"
cp "$work/summary.md" "$work/summary.json" "$out/"
python - "$work" "$out/histories.json" <<'PY'
import json, sys, pathlib
work = pathlib.Path(sys.argv[1])
runs = {p.parent.name: json.loads(p.read_text()) for p in sorted(work.glob("*/history.json"))}
pathlib.Path(sys.argv[2]).write_text(json.dumps(runs))
PY
python scripts/export_model.py "$work/conv-s0" "$out/model"
