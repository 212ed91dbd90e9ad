// Opens the viewer page in headless Chromium (software WebGL), waits for the 3D panel to draw the
// recording at the requested time, and writes a PNG.
//   node shoot.js URL OUT.png [WIDTH HEIGHT]
const puppeteer = require("puppeteer-core");

(async () => {
  const [url, out, width = "1280", height = "720"] = process.argv.slice(2);
  const browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           "--ignore-gpu-blocklist", `--window-size=${width},${height}`],
    defaultViewport: { width: Number(width), height: Number(height) },
  });
  const page = await browser.newPage();
  const errors = [];
  page.on("console", (m) => {
    if (m.type() === "error" || m.type() === "warn" || process.env.VERBOSE) {
      const line = `[${m.type()}] ${m.text()}`.slice(0, 400);
      errors.push(line);
      if (process.env.VERBOSE) console.error(line);
    }
  });
  page.on("response", (r) => { if (r.status() >= 400) errors.push(`[http ${r.status()}] ${r.url()}`); });
  page.on("pageerror", (err) => { errors.push(`[pageerror] ${err.message}`); console.error(`[pageerror] ${err.message}`); });
  await page.goto(url, { waitUntil: "load", timeout: 120000 });
  await page.waitForSelector("canvas", { timeout: 120000 });
  // Let the remote source load, the deep-link seek happen and the panel render a few frames.
  await new Promise((r) => setTimeout(r, Number(process.env.SETTLE_MS ?? 20000)));
  await page.screenshot({ path: out });
  console.error(`wrote ${out}; ${errors.length} console warnings/errors`);
  for (const e of errors.slice(0, Number(process.env.SHOW_ERRORS ?? 0))) console.error(e);
  await browser.close();
})().catch((err) => { console.error(err); process.exit(1); });
