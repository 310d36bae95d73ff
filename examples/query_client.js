// Ask `ripple query` one scene at a time over a pipe it keeps open (JSON lines both ways).
// node examples/query_client.js MODEL.json [path/to/ripple]
const { spawn } = require("child_process");
const readline = require("readline");
const [model, ripple = "ripple"] = process.argv.slice(2);
const q = spawn(ripple, ["query", "--surrogate", model, "--stdin", "jsonl"]);
const lines = readline.createInterface({ input: q.stdout })[Symbol.asyncIterator]();
async function ask(scene) {  // one line out, one line back: the answer, or {line, error}
  q.stdin.write(JSON.stringify(scene) + "\n");
  return JSON.parse((await lines.next()).value);
}
(async () => {
  for (const mu of [1.0, 1.5, 2.0]) {
    const a = await ask({ xi1: 10, xi2: 0.1, mu });
    console.log(`mu ${mu}: F_c ${a.pull_off_force.toFixed(4)}, P(strengthening) ${a.p_strengthening.toFixed(3)}`);
  }
  q.stdin.end();
})();
