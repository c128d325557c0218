// `npm test`: tokenises RMR lines with the TextMate grammar (the same engine
// VS Code uses) and checks the scopes of their tokens.
import * as fs from "fs";
import * as path from "path";
import * as oniguruma from "vscode-oniguruma";
import * as textmate from "vscode-textmate";

const root = path.join(__dirname, "..");

async function main(): Promise<void> {
  const wasm = fs.readFileSync(path.join(root, "node_modules/vscode-oniguruma/release/onig.wasm"));
  await oniguruma.loadWASM(wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength));
  const registry = new textmate.Registry({
    onigLib: Promise.resolve({
      createOnigScanner: (sources: string[]) => new oniguruma.OnigScanner(sources),
      createOnigString: (s: string) => new oniguruma.OnigString(s),
    }),
    loadGrammar: async () => {
      const file = path.join(root, "syntaxes/rmr.tmLanguage.json");
      return textmate.parseRawGrammar(fs.readFileSync(file, "utf8"), file);
    },
  });
  const grammar = await registry.loadGrammar("source.rmr");
  if (!grammar) throw new Error("grammar did not load");

  const expect: Array<[string, string, string]> = [
    ["type action moveto(robot R, area A) ensures location(R, A).", "moveto", "entity.name.type.predicate.rmr"],
    ["type action moveto(robot R, area A) ensures location(R, A).", "robot", "storage.type.rmr"],
    ["type action moveto(robot R, area A) ensures location(R, A).", "ensures", "keyword.other.ensures.rmr"],
    ["location(R, L), L = s -o moveto (R, t).", "-o", "keyword.operator.arrow.linear.rmr"],
    ["location(R, L), L = s -o moveto (R, t).", "moveto", "entity.name.function.predicate.rmr"],
    ["location(R, L), L = s -o moveto (R, t).", "R", "variable.other.rmr"],
    ["location(R, L), L = s -o moveto (R, t).", "s", "constant.other.atom.rmr"],
    ["?location(R, middle).", "?", "keyword.operator.goal.rmr"],
    ["!id(r1, 3). // the id", "!", "keyword.operator.persistent.rmr"],
    ["!id(r1, 3). // the id", "3", "constant.numeric.integer.rmr"],
    ["!id(r1, 3). // the id", "// the id", "comment.line.double-slash.rmr"],
    ["count(R, N), N != 0 :- done(R, 2.5e3, \"a\\\"b\").", "!=", "keyword.operator.comparison.rmr"],
    ["count(R, N), N != 0 :- done(R, 2.5e3, \"a\\\"b\").", ":-", "keyword.operator.arrow.persistent.rmr"],
    ["count(R, N), N != 0 :- done(R, 2.5e3, \"a\\\"b\").", "2.5e3", "constant.numeric.float.rmr"],
    ["include \"formation.rmr\".", "include", "keyword.other.rmr"],
    ["assert(left(R), location(R, t), 10, report(R)).", "assert", "keyword.other.rmr"],
    ["/* block */ p(R).", "/*", "comment.block.rmr"],
  ];
  let failures = 0;
  for (const [line, text, scope] of expect) {
    const { tokens } = grammar.tokenizeLine(line, textmate.INITIAL);
    const hit = tokens.find((t) => line.slice(t.startIndex, t.endIndex) === text);
    const scopes = hit ? hit.scopes : [];
    if (!scopes.includes(scope)) {
      failures++;
      console.error(`FAIL ${JSON.stringify(text)} in ${JSON.stringify(line)}: ${scopes.join(" ")}`);
    }
  }
  console.log(`${expect.length - failures}/${expect.length} grammar checks passed`);
  process.exit(failures ? 1 : 0);
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
