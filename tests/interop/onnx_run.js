// Runs an ONNX policy with ONNX Runtime (npm's onnxruntime-node) on a batch of observations:
//   node onnx_run.js MODEL OBSERVATIONS ROWS OUT_DIR
// OBSERVATIONS is ROWS x obs_dim float32, little-endian, row-major (obs_dim read off the model's
// input), OUT_DIR/<output>.bin gets each output the same way; prints one line per output,
// "<name> <dims>". ONNX Runtime is found through NODE_PATH (the directory npm installed it in).
'use strict';
const fs = require('fs');
const path = require('path');
const ort = require('onnxruntime-node');

async function main() {
  const [model, observations, rowsText, outDir] = process.argv.slice(2);
  if (!outDir) throw new Error('usage: node onnx_run.js MODEL OBSERVATIONS ROWS OUT_DIR');
  const rows = Number(rowsText);
  const session = await ort.InferenceSession.create(model);
  const bytes = fs.readFileSync(observations);
  const data = new Float32Array(bytes.buffer, bytes.byteOffset, bytes.length / 4);
  if (data.length % rows !== 0) throw new Error(`${data.length} floats are not ${rows} rows`);
  const input = new ort.Tensor('float32', data, [rows, data.length / rows]);
  const results = await session.run({[session.inputNames[0]]: input});
  for (const name of session.outputNames) {
    const t = results[name];
    fs.writeFileSync(path.join(outDir, name + '.bin'),
                     Buffer.from(t.data.buffer, t.data.byteOffset, t.data.byteLength));
    console.log(`${name} ${t.dims.join(' ')}`);
  }
}

main().catch((e) => {
  console.error(`onnx_run.js: ${e.message}`);
  process.exit(1);
});
