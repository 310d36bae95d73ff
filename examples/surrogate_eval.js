// The surrogate's every output from docs/surrogate-format.md alone, in plain JavaScript (no libraries).
// node examples/surrogate_eval.js MODEL.json xi1 xi2 mu [delta_max] [--surface S] [--offset X [Y]]
//   -> one JSON line, the keys of `ripple query --json`
// (delta_max: the fourth input of a format-4 model that has it, required there; --surface and
// --offset: the surface the query is about, default concentric and centred, refused where the
// model (format 5, "surface") describes another)
const fs = require("fs");
const Z = 1.959963984540054, TOL = 1e-9;

function k(n, a, b) {  // kernel tree between two unit-cube points; same: a and b are one point (white noise counts)
  switch (n.class) {
    case "Sum": return k(n.k1, a, b) + k(n.k2, a, b);
    case "Product": return k(n.k1, a, b) * k(n.k2, a, b);
    case "ConstantKernel": return n.constant_value;
    case "WhiteKernel": return a === b ? n.noise_level : 0;
    case "AmplitudeWhite":  // version 8: noise_level * gain ** |u_dim - zero|
      return a === b ? n.noise_level * Math.exp(Math.abs(a[n.dim] - n.zero) * Math.log(n.gain)) : 0;
    case "LinearFactor": return (a[n.dim] - n.zero) * (b[n.dim] - n.zero);
    case "RBF": case "Matern": {
      const ls = Array.isArray(n.length_scale) ? n.length_scale : [0, 1, 2].map(() => n.length_scale);
      const d = Math.sqrt(a.reduce((s, x, j) => s + ((x - b[j]) / ls[j]) ** 2, 0));
      const nu = n.class === "RBF" || n.nu === "inf" ? Infinity : n.nu;
      if (nu === Infinity) return Math.exp(-0.5 * d * d);
      if (nu === 0.5) return Math.exp(-d);
      if (nu === 1.5) return (1 + Math.sqrt(3) * d) * Math.exp(-Math.sqrt(3) * d);
      if (nu === 2.5) return (1 + Math.sqrt(5) * d + 5 * d * d / 3) * Math.exp(-Math.sqrt(5) * d);
    }
  }
  throw new Error(`kernel ${n.class} not supported`);
}

function cholesky(A) {  // lower L with L L^T = A
  const n = A.length, L = A.map(() => new Array(n).fill(0));
  for (let i = 0; i < n; i++)
    for (let j = 0; j <= i; j++) {
      let s = A[i][j];
      for (let p = 0; p < j; p++) s -= L[i][p] * L[j][p];
      L[i][j] = i === j ? Math.sqrt(s) : s / L[j][j];
    }
  return L;
}

const inv = (t, y) => t.kind === "log" ? Math.exp(y) : t.kind === "asinh" ? t.scale * Math.sinh(y) : y;
const dinv = (t, y) => t.kind === "log" ? Math.exp(y) : t.kind === "asinh" ? t.scale * Math.cosh(y) : 1;
function erfc(x) {  // the Taylor series of erf below |x| = 2, Laplace's continued fraction above
  const z = Math.abs(x);
  let r;
  if (z < 2) {
    let s = 0, term = z;
    for (let n = 0; Math.abs(term) > 1e-17; n++) { s += term / (2 * n + 1); term *= -z * z / (n + 1); }
    r = 1 - (2 / Math.sqrt(Math.PI)) * s;
  } else {
    let f = 0;
    for (let n = 80; n >= 1; n--) f = n / 2 / (z + f);
    r = Math.exp(-z * z) / Math.sqrt(Math.PI) / (z + f);
  }
  return x >= 0 ? r : 2 - r;
}
function smooth(tab, mu) {  // linear in (ln mu, ln F), the node's value at a node, clamped at the ends
  const m = tab.mu, f = tab.pull_off_force, n = m.length;
  for (let i = 0; i < n; i++) if (Math.abs(mu - m[i]) <= 1e-12 * m[i]) return f[i];
  if (mu <= m[0]) return f[0];
  if (mu >= m[n - 1]) return f[n - 1];
  let i = 0; while (m[i + 1] < mu) i++;
  const t = (Math.log(mu) - Math.log(m[i])) / (Math.log(m[i + 1]) - Math.log(m[i]));
  return Math.exp((1 - t) * Math.log(f[i]) + t * Math.log(f[i + 1]));
}

function priorMean(model, name, u) {  // the physics prior's p (the page's "Prior", steps 0-4); 0 without one
  const sp = model.targets[name].prior, P = model.prior;
  if (!sp) return 0;
  const raw = (j) => { const s = model.inputs[j], t = s.lo + u[j] * s.scale; return s.transform === "log10" ? 10 ** t : t; };
  let v2 = u[1];
  if (P.attenuation) {
    const a = P.attenuation.coefficients, L1 = Math.log(raw(0)), Lm = Math.log(raw(2)), s2 = model.inputs[1];
    let g = Math.exp(-Math.exp(a[0] + a[1] * L1 + a[2] * Lm + a[3] * L1 * Lm));
    const x2 = Math.abs(raw(1));  // version 6: the flattening factor, 1 where xi2 = 0
    if (P.attenuation.kind === "amplitude-loglog-flattening" && x2 > 0)
      g *= Math.exp(-Math.exp(a[4] + a[5] * Math.log(raw(0) * x2 / raw(2))));
    v2 = (g * raw(1) - s2.lo) / s2.scale;
  }
  const loc = (n, x) => {
    const K = n.length - 1;
    if (K === 0) return [0, 0, 0];
    const i = Math.max(0, Math.min(K - 1, n.filter((v) => v <= x).length - 1));
    return [i, Math.min(1, Math.max(0, (x - n[i]) / (n[i + 1] - n[i]))), i + 1];
  };
  const wd = sp.feature === "asinh_wd_guduru";  // version 6: asinh of Guduru's loop area / the W_d scale
  const [i, t, i1] = loc(P.u1, u[0]), [j, r, j1] = loc(P.u2, v2), T = P.tables[wd ? "wd_guduru" : sp.feature];
  const at = (l) => (A) => (l === null ? A : A[l]);  // version 7: the s table's layer l (a mu node)
  const bi = (g) => (1 - t) * (1 - r) * g(T[i][j]) + t * (1 - r) * g(T[i1][j]) + (1 - t) * r * g(T[i][j1]) + t * r * g(T[i1][j1]);
  let v;
  if (Array.isArray(T[0][0])) {  // trilinear: the two layers around u3, linear between them
    const [k, w, k1] = loc(P.u3, u[2]);
    v = (1 - w) * bi(at(k)) + w * bi(at(k1));
  } else v = bi(at(null));
  const f = wd ? Math.asinh(v / model.targets[name].transform.scale) : v;
  const o = sp.offset === "log_pull_off_smooth" ? Math.log(smooth(model.smooth_table, raw(2))) : 0;
  return o + (sp.coefficients[0] + sp.coefficients[1] * u[2]) * f;
}

const SCHEMA = "ripple-adhesion-surrogate", VERSIONS = [1, 2, 3, 4, 5, 6, 7, 8];

function predict(model, xi1, xi2, mu, delta_max) {
  // docs, "Top level": a reader checks the schema's name and version and refuses anything else
  const sc = model.schema || {};
  if (sc.name !== SCHEMA) throw new Error(`schema name is ${JSON.stringify(sc.name)}, expected "${SCHEMA}"`);
  if (!VERSIONS.includes(sc.version)) throw new Error(`schema version ${sc.version} is not supported (this code reads versions ${VERSIONS.join(", ")})`);
  const n = model.inputs.length, x = [xi1, xi2, mu, delta_max].slice(0, n), u = [], outside = [];
  if (n === 4 && delta_max === undefined) throw new Error("delta_max is an input of this model");
  // the physical range of any query (docs, "Refused queries"): xi1 >= 0, mu > 0
  if (!(xi1 >= 0)) throw new Error(`xi1 = ${xi1} must be >= 0 (ripple wavenumber k c_r; 0 is the smooth sphere)`);
  if (!(mu > 0)) throw new Error(`mu = ${mu} must be > 0 (the Tabor parameter)`);
  if (delta_max !== undefined && !(delta_max > 0)) throw new Error(`delta_max = ${delta_max} must be > 0`);
  model.inputs.forEach((s, j) => {
    if (s.transform === "log10" && !(x[j] > 0)) throw new Error(`${s.name} must be > 0`);
    u.push(((s.transform === "log10" ? Math.log10(x[j]) : x[j]) - s.lo) / s.scale);
    if (u[j] < -TOL || u[j] > (s.hi - s.lo) / s.scale + TOL) outside.push(s.name);
  });
  const U = model.X_train, out = n === 4 ? { xi1, xi2, mu, delta_max } : { xi1, xi2, mu };
  for (const [name, g] of Object.entries(model.targets)) {
    const ks = U.map((b) => k(g.kernel, u, b));
    const m = g.y_std * ks.reduce((s, v, i) => s + v * g.alpha_[i], 0) + g.y_mean + priorMean(model, name, u);
    const L = cholesky(U.map((a, i) => U.map((b, j) => k(g.kernel, a, i === j ? a : b) + (i === j ? g.nugget : 0))));
    const v = [];
    for (let i = 0; i < U.length; i++) { let s = ks[i]; for (let p = 0; p < i; p++) s -= L[i][p] * v[p]; v.push(s / L[i][i]); }
    const sd = g.y_std * Math.sqrt(Math.max(0, k(g.kernel, u, u) - v.reduce((s, w) => s + w * w, 0)));
    const key = g.output, clip = key === "dissipated_energy" ? (w) => Math.max(0, w) : (w) => w;
    if (key === "s") { out.s = m; out.s_std = sd; continue; }
    Object.assign(out, { [key]: clip(inv(g.transform, m)), [key + "_std"]: Math.abs(dinv(g.transform, m)) * sd,
      [key + "_lo95"]: clip(inv(g.transform, m - Z * sd)), [key + "_hi95"]: clip(inv(g.transform, m + Z * sd)) });
    if (key === "pull_off_force" && !model.targets.asinh_dissipated_energy)  // no W_d GP (format 4,
      for (const x of ["", "_std", "_lo95", "_hi95"]) out["dissipated_energy" + x] = null;  // load control)
  }
  out.p_strengthening = 0.5 * erfc(-(out.s / Math.max(out.s_std, 1e-300)) / Math.SQRT2);
  out.pull_off_smooth = smooth(model.smooth_table, mu);
  out.strengthening_ratio = Math.exp(out.s);
  return Object.assign(out, { extrapolated: outside.length > 0, outside });
}

function surfaceOf(model) {  // the page's "Surface": a file without the block is concentric, centred
  const s = model.surface || { kind: "concentric", offset: [0, 0] };
  return { kind: s.kind, offset: (s.offset || [0, 0]).map(Number) };
}
function checkSurface(model, kind = "concentric", offset = [0, 0]) {  // refuse another surface
  const have = surfaceOf(model), off = [Number(offset[0] || 0), Number(offset[1] || 0)];
  const say = (k, o) => k + (o[0] === 0 && o[1] === 0 ? "" : ` with the sphere offset by (${o[0]}, ${o[1]})`);
  if (have.kind === kind && have.offset.every((v, j) => Math.abs(v - off[j]) <= 1e-12)) return;
  throw new Error(`surface: this model describes ${say(have.kind, have.offset)}, the query asks for ${say(kind, off)}`);
}

module.exports = { predict, checkSurface, surfaceOf };
if (require.main === module) {
  const args = process.argv.slice(2), file = args.shift(), q = [];
  let kind = "concentric", offset = [0, 0];
  while (args.length) {
    const a = args.shift();
    if (a === "--surface") kind = args.shift();
    else if (a === "--offset") { offset = [Number(args.shift())]; if (args.length && !args[0].startsWith("--")) offset.push(Number(args.shift())); }
    else q.push(Number(a));
  }
  const model = JSON.parse(fs.readFileSync(file, "utf8"));
  checkSurface(model, kind, offset);
  console.log(JSON.stringify(predict(model, ...q)));
}
