// Tokenize .act files with the real VS Code TextMate engine (vscode-textmate + vscode-oniguruma).
// usage: node tokenize.mjs GRAMMAR.json FILE...   → JSON on stdout:
//   {"FILE": [[line, startIndex, endIndex, [scopes...]], ...], ...}
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";
import path from "node:path";

const require = createRequire(import.meta.url);
const here = path.dirname(fileURLToPath(import.meta.url));
const vsctm = require("vscode-textmate");
const oniguruma = require("vscode-oniguruma");

const [grammarPath, ...files] = process.argv.slice(2);
const wasm = readFileSync(path.join(here, "node_modules", "vscode-oniguruma", "release", "onig.wasm")).buffer;
await oniguruma.loadWASM(wasm);

const registry = new vsctm.Registry({
  onigLib: Promise.resolve({
    createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
    createOnigString: (s) => new oniguruma.OnigString(s),
  }),
  loadGrammar: async (scopeName) =>
    scopeName === "source.act" ? vsctm.parseRawGrammar(readFileSync(grammarPath, "utf8"), grammarPath) : null,
});

const grammar = await registry.loadGrammar("source.act");
const out = {};
for (const file of files) {
  const lines = readFileSync(file, "utf8").split("\n");
  let state = vsctm.INITIAL;
  const tokens = [];
  lines.forEach((line, i) => {
    const r = grammar.tokenizeLine(line, state);
    for (const t of r.tokens) tokens.push([i + 1, t.startIndex, t.endIndex, t.scopes]);
    state = r.ruleStack;
  });
  out[file] = tokens;
}
process.stdout.write(JSON.stringify(out));
