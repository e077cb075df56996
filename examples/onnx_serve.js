// Serves a policy simba exported (examples/onnx_serving.cpp) with ONNX Runtime (npm's
// onnxruntime-node): runs DIR/policy.onnx on DIR/check.json's observations and compares its
// torques with simba's; exits 1 if they differ by more than 1e-5 of the largest.
//   NODE_PATH=<npm prefix>/node_modules node examples/onnx_serve.js DIR
'use strict';
const fs = require('fs');
const path = require('path');
const ort = require('onnxruntime-node');

async function main() {
  const dir = process.argv[2] || '.';
  const session = await ort.InferenceSession.create(path.join(dir, 'policy.onnx'));
  const check = JSON.parse(fs.readFileSync(path.join(dir, 'check.json'), 'utf8'));
  const rows = check.observations.length;
  // One observation per row, as the model's input "observation" [batch, 3] says.
  const input = new ort.Tensor('float32', Float32Array.from(check.observations.flat()), [rows, 3]);
  const {action} = await session.run({observation: input});
  const torques = Array.from(action.data);
  console.log('ONNX Runtime: torques ' + torques.map((t) => t.toFixed(6)).join(' '));
  const scale = Math.max(...check.torques.map(Math.abs), 1e-30);
  const error = Math.max(...torques.map((t, i) => Math.abs(t - check.torques[i]))) / scale;
  console.log(`largest difference from simba: ${error.toPrecision(2)} of the largest (bound 1e-5)`);
  if (!(error <= 1e-5)) process.exit(1);
}

main().catch((e) => {
  console.error(`onnx_serve.js: ${e.message}`);
  process.exit(1);
});
