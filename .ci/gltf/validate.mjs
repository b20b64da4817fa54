// The Khronos glTF validator over each file given: prints one JSON line per file
// ({file, errors, warnings, infos, hints, messages}) and exits 1 if any file has an error.
import fs from "node:fs";
import validator from "gltf-validator";

let failed = false;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: file,
    maxIssues: 100,
  });
  const i = report.issues;
  const messages = i.messages.map((m) => `${m.severity} ${m.code} ${m.pointer ?? ""}: ${m.message}`);
  console.log(JSON.stringify({
    file,
    errors: i.numErrors,
    warnings: i.numWarnings,
    infos: i.numInfos,
    hints: i.numHints,
    messages,
  }));
  if (i.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
