#!/bin/bash
# interop_examples: the two examples of docs/weights.md, end to end, each checking its own agreement
# (exit 1 beyond 1e-5 relative):
#   PyTorch saves a SimBa actor (examples/torch_policy.py), simba loads it and acts
#   (torch_policy_in_cpp) on PyTorch's observations, against PyTorch's actions;
#   simba trains SAC on Pendulum and exports ONNX (onnx_serving), ONNX Runtime runs it
#   (examples/onnx_serve.js), against simba's actions.
# usage: examples_test.sh SOURCE_DIR TORCH_POLICY_IN_CPP ONNX_SERVING PYTHON NODE NODE_MODULES
# ($SIMBA_INTEROP_PYTHON, $SIMBA_INTEROP_NODE, $SIMBA_INTEROP_NODE_MODULES override the last three).
# A missing tool runs what it can and then prints "[  SKIPPED ]" naming it (ctest: skipped).
set -u
src=$1 torch_policy_in_cpp=$2 onnx_serving=$3
python=${SIMBA_INTEROP_PYTHON:-$4} node=${SIMBA_INTEROP_NODE:-$5}
modules=${SIMBA_INTEROP_NODE_MODULES:-$6}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
skipped=()
run() {
  echo "+ $*"
  "$@" || { echo "FAILED: $*"; exit 1; }
}

if "$python" -c "import torch" 2>/dev/null; then
  run "$python" "$src/examples/torch_policy.py" "$work"
  run "$torch_policy_in_cpp" "$work"
else
  skipped+=("PyTorch example: $python cannot import torch (apt-get install python3-torch)")
fi

run "$onnx_serving" "$work"
if [ ! -x "$node" ]; then
  skipped+=("ONNX Runtime example: no Node.js at $node (apt-get install nodejs)")
elif [ ! -d "$modules/onnxruntime-node" ]; then
  skipped+=("ONNX Runtime example: no onnxruntime-node in $modules (npm install \
--ignore-scripts --prefix build/interop_npm onnxruntime-node@1.30.0)")
else
  NODE_PATH="$modules" run "$node" "$src/examples/onnx_serve.js" "$work"
fi

for why in "${skipped[@]}"; do echo "[  SKIPPED ] $why"; done
[ ${#skipped[@]} -eq 0 ] && echo "both examples agree within 1e-5"
exit 0
