// Tokenises files with the extension's TextMate grammar, as VS Code does (vscode-textmate with the
// Oniguruma regex engine compiled to WebAssembly), and prints one JSON object: file stem → the tokens
// of each line with their innermost scope (whitespace and unscoped text left out). The Rust suite
// (tests/suite/lsp.rs) snapshots it for every bundled mission.
//
// Usage: node test/tokenize.mjs FILE...
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { basename, dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const vsctm = require("vscode-textmate");
const oniguruma = require("vscode-oniguruma");

const here = dirname(fileURLToPath(import.meta.url));
const wasm = readFileSync(join(dirname(require.resolve("vscode-oniguruma")), "onig.wasm")).buffer;
await oniguruma.loadWASM(wasm);

const registry = new vsctm.Registry({
  onigLib: Promise.resolve({
    createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
    createOnigString: (s) => new oniguruma.OnigString(s),
  }),
  loadGrammar: async (scopeName) => {
    if (scopeName !== "source.amc-mission") return null;
    const path = join(here, "..", "syntaxes", "amc-mission.tmLanguage.json");
    return vsctm.parseRawGrammar(readFileSync(path, "utf8"), path);
  },
});

const grammar = await registry.loadGrammar("source.amc-mission");
const out = {};
for (const file of process.argv.slice(2)) {
  const lines = readFileSync(file, "utf8").split("\n");
  let state = vsctm.INITIAL;
  const shown = [];
  lines.forEach((line, i) => {
    const r = grammar.tokenizeLine(line, state);
    state = r.ruleStack;
    const tokens = r.tokens
      .map((t) => {
        const text = line.slice(t.startIndex, t.endIndex);
        const scope = t.scopes[t.scopes.length - 1].replace(/\.amc-mission$/, "");
        return { text, scope };
      })
      .filter((t) => t.text.trim() !== "" && t.scope !== "source");
    if (tokens.length > 0) {
      shown.push(`${i + 1}: ` + tokens.map((t) => `${JSON.stringify(t.text)}=${t.scope}`).join(" "));
    }
  });
  out[basename(file).replace(/\.mission$/, "")] = shown.join("\n") + "\n";
}
process.stdout.write(JSON.stringify(out));
