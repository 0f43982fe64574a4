// Validates a .glb with the Khronos glTF validator (npm gltf-validator).
// Usage: NODE_PATH="$(npm root -g)" node scripts/gltf_validate.js FILE.glb
// Prints the issue counts and every error or warning; exits 1 when there are errors.
const fs = require("fs");
const validator = require("gltf-validator");

const path = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(path));
validator
  .validateBytes(bytes, { maxIssues: 100 })
  .then((report) => {
    const i = report.issues;
    console.log(`gltf-validator ${report.validatorVersion}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
    for (const m of i.messages) {
      if (m.severity <= 1) console.log(`  [${m.severity === 0 ? "error" : "warning"}] ${m.code} ${m.pointer || ""}: ${m.message}`);
    }
    process.exit(i.numErrors > 0 ? 1 : 0);
  })
  .catch((e) => {
    console.error("validator failed:", e);
    process.exit(2);
  });
