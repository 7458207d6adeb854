// Validate a glTF file with the Khronos glTF validator (npm package gltf-validator) and print
// its report as JSON on standard output. Usage: node gltf_validate.mjs FILE
// The package is looked up in the folder named by FESTVIS_GLTF_VALIDATOR (a node_modules folder
// or the folder npm installed into), else by Node's usual resolution.
import fs from 'fs';
import path from 'path';
import {createRequire} from 'module';

const where = process.env.FESTVIS_GLTF_VALIDATOR;
const require = createRequire(where ? path.resolve(where, 'x.js') : import.meta.url);
const validator = require('gltf-validator');
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
const report = await validator.validateBytes(data, {
  uri: path.basename(file),
  maxIssues: 0,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    try {
      resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri)))));
    } catch (e) {
      reject(e.toString());
    }
  }),
});
process.stdout.write(JSON.stringify(report) + '\n');
