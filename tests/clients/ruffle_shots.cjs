#!/usr/bin/env node
// Play SWF movies in Ruffle (npm @ruffle-rs/ruffle, WebAssembly) inside one headless Chromium
// session (playwright-core), screenshot each one's first frame and report what Ruffle said.
//
//   node ruffle_shots.cjs OUT_DIR MOVIE.swf [MOVIE.swf ...]
//
// Run from a folder whose node_modules holds @ruffle-rs/ruffle and playwright-core. The movies
// are served from an in-process HTTP server on 127.0.0.1 (random port, closed at the end).
// Prints one JSON line per movie: {"swf", "png", "metadata", "problems": [...]}; Ruffle reports
// malformed files only through console lines with WARN or ERROR, which count as problems, as do
// page errors and failed loads. Exit status 0 when every movie played without a problem.
"use strict";
const http = require("http");
const fs = require("fs");
const os = require("os");
const path = require("path");
const { createRequire } = require("module");
const req = createRequire(path.join(process.cwd(), "noop.js"));
const { chromium } = req("playwright-core");
const ruffleDir = path.dirname(req.resolve("@ruffle-rs/ruffle/package.json"));

const [outDir, ...movies] = process.argv.slice(2);
if (!outDir || movies.length === 0) { console.error("usage: ruffle_shots.cjs OUT_DIR MOVIE.swf..."); process.exit(2); }

// the stage size from the header (FWS or CWS)
function stageSize(b) {
  const sig = b.slice(0, 3).toString();
  if (sig === "CWS") b = Buffer.concat([b.slice(0, 8), require("zlib").inflateSync(b.slice(8))]);
  else if (sig !== "FWS") return [550, 400];
  let bit = 64;
  const rd = (n) => { let v = 0; for (let i = 0; i < n; i++, bit++) v = (v * 2) + ((b[bit >> 3] >> (7 - (bit & 7))) & 1); return v; };
  const sgn = (v, n) => (v >= 2 ** (n - 1)) ? v - 2 ** n : v;
  const n = rd(5); const x0 = sgn(rd(n), n), x1 = sgn(rd(n), n), y0 = sgn(rd(n), n), y1 = sgn(rd(n), n);
  return [Math.round((x1 - x0) / 20), Math.round((y1 - y0) / 20)];
}

const page = (W, H, swf) => `<!doctype html><html><head><meta charset="utf-8">
<style>html,body{margin:0;padding:0;background:#fff}#c{width:${W}px;height:${H}px}</style></head>
<body><div id="c"></div>
<script>
window.RufflePlayer = window.RufflePlayer || {};
window.RufflePlayer.config = { polyfills: false, publicPath: "/ruffle/" };
window.addEventListener("DOMContentLoaded", () => {
  const player = window.RufflePlayer.newest().createPlayer();
  player.id = "player";
  player.style.width = "${W}px"; player.style.height = "${H}px";
  document.getElementById("c").appendChild(player);
  window.__player = player;
  player.ruffle().load({ url: "/movie/${swf}", autoplay: "on", unmuteOverlay: "hidden", splashScreen: false,
    letterbox: "off", contextMenu: "off", logLevel: "info", preferredRenderer: "canvas",
    warnOnUnsupportedContent: false, allowScriptAccess: false, openUrlMode: "deny", allowNetworking: "none" })
    .then(() => { window.__loaded = true; }, (e) => { window.__loadError = String(e); });
});
</script><script src="/ruffle/ruffle.js"></script></body></html>`;

const mime = { ".js": "text/javascript", ".wasm": "application/wasm", ".map": "application/json" };
const served = new Map(movies.map((m, i) => [`${i}.swf`, m]));
const sizes = new Map();
const server = http.createServer((rq, rs) => {
  const u = decodeURIComponent(rq.url.split("?")[0]);
  if (u.startsWith("/page/")) {
    const name = path.basename(u);
    const [W, H] = sizes.get(name);
    rs.writeHead(200, { "content-type": "text/html" }); return rs.end(page(W, H, name));
  }
  if (u === "/favicon.ico") { rs.writeHead(204); return rs.end(); }
  if (u.startsWith("/movie/") && served.has(path.basename(u))) {
    rs.writeHead(200, { "content-type": "application/x-shockwave-flash" });
    return rs.end(fs.readFileSync(served.get(path.basename(u))));
  }
  if (u.startsWith("/ruffle/")) {
    const f = path.join(ruffleDir, path.basename(u));
    if (fs.existsSync(f)) { rs.writeHead(200, { "content-type": mime[path.extname(f)] || "application/octet-stream" }); return fs.createReadStream(f).pipe(rs); }
  }
  rs.writeHead(404); rs.end();
});

(async () => {
  await new Promise((r) => server.listen(0, "127.0.0.1", r));
  const port = server.address().port;
  const userDir = fs.mkdtempSync(path.join(os.tmpdir(), "ruffle-chrome-"));
  let failed = 0;
  const ctx = await chromium.launchPersistentContext(userDir, {
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true,
    viewport: { width: 800, height: 600 }, deviceScaleFactor: 1,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader"],
  });
  try {
    for (const [name, file] of served) {
      const [W, H] = stageSize(fs.readFileSync(file));
      sizes.set(name, [W, H]);
      const problems = [];
      const pg = await ctx.newPage();
      await pg.setViewportSize({ width: W, height: H });
      pg.on("console", (m) => {
        const t = m.text();
        if (/%c(ERROR|WARN)%c|panic/i.test(t) || m.type() === "error") problems.push(t.replace(/%c/g, "").split("\n")[0]);
      });
      pg.on("pageerror", (e) => problems.push(`pageerror: ${e}`));
      await pg.goto(`http://127.0.0.1:${port}/page/${name}`);
      await pg.waitForFunction(() => window.__loadError || (window.__player && window.__player.ruffle().metadata), null, { timeout: 60000 });
      // give the renderer a moment to paint the first frame
      await pg.waitForTimeout(500);
      const info = await pg.evaluate(() => ({ loadError: window.__loadError || null, metadata: window.__player.ruffle().metadata }));
      if (info.loadError) problems.push(`load error: ${info.loadError}`);
      if (!info.metadata) problems.push("no metadata");
      const png = path.join(outDir, path.basename(file).replace(/\.swf$/i, "") + ".ruffle.png");
      await pg.locator("#player").screenshot({ path: png });
      console.log(JSON.stringify({ swf: file, png, metadata: info.metadata, problems }));
      if (problems.length) failed++;
      await pg.close();
    }
  } finally {
    await ctx.close();
    server.close();
    fs.rmSync(userDir, { recursive: true, force: true });
  }
  process.exit(failed ? 1 : 0);
})().catch((e) => { console.error(e); server.close(); process.exit(1); });
