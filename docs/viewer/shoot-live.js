// Live mode of the screenshot: opens the viewer page on a Foxglove WebSocket URL in headless
// Chromium, touches READY_FILE once the 3D panel is up, then screenshots the page as often as it
// can from READY_FILE.go to READY_FILE.stop (or SECONDS) and writes the frame that shows most of
// the robot (grey links) and of the push arrow (magenta, the /scene push colour). KEEP_DIR=DIR
// keeps every frame.
//   node shoot-live.js URL OUT.png READY_FILE SECONDS
const fs = require("fs");
const puppeteer = require("puppeteer-core");

(async () => {
  const [url, out, readyFile, seconds] = process.argv.slice(2);
  const browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
    defaultViewport: { width: 1600, height: 900 },
  });
  const page = await browser.newPage();
  page.on("console", (m) => {
    const text = m.text();
    if (process.env.VERBOSE) console.error(`[${m.type()}] ${text}`.slice(0, 300));
  });
  await page.goto(url, { waitUntil: "load", timeout: 180000 });
  await page.waitForSelector("canvas", { timeout: 180000 });
  fs.writeFileSync(readyFile, "");
  const frames = [];
  let total = 0;
  // Captures from READY_FILE.go (touched some seconds into the run) to READY_FILE.stop (the run's
  // physics finished) or SECONDS.
  while (!fs.existsSync(`${readyFile}.go`)) await new Promise((r) => setTimeout(r, 50));
  const end = Date.now() + Number(seconds) * 1000;
  while (Date.now() < end && !fs.existsSync(`${readyFile}.stop`)) {
    const shot = await page.screenshot({ encoding: "base64" });
    total++;
    if (process.env.KEEP_DIR) fs.writeFileSync(`${process.env.KEEP_DIR}/shot-${String(total).padStart(2, "0")}.png`, Buffer.from(shot, "base64"));
    frames.push(shot);
  }
  if (frames.length === 0) throw new Error("no frame during the run");
  // Score each frame in a blank page's 2D canvas, right of the side bar: the robot's grey links
  // (r = g = b within 100..190) plus the push arrow's magenta, weighted up.
  const probe = await browser.newPage();
  let best = frames.length - 1;
  let bestScore = -1;
  let bestMagenta = 0;
  for (let i = 0; i < frames.length; i++) {
    const [grey, magenta] = await probe.evaluate(async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width; c.height = img.height;
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      const x0 = Math.round(img.width * 0.28);
      const d = g.getImageData(x0, 0, img.width - x0, Math.round(img.height * 0.9)).data;
      let ng = 0;
      let nm = 0;
      for (let k = 0; k < d.length; k += 4) {
        const [r, gg, b] = [d[k], d[k + 1], d[k + 2]];
        if (r > 150 && gg < 70 && b > 130) nm++;
        else if (r >= 100 && r <= 190 && Math.abs(r - gg) < 8 && Math.abs(gg - b) < 12) ng++;
      }
      return [ng, nm];
    }, frames[i]);
    const score = grey + 50 * magenta;
    if (score > bestScore) { best = i; bestScore = score; bestMagenta = magenta; }
  }
  fs.writeFileSync(out, Buffer.from(frames[best], "base64"));
  console.error(`wrote ${out}: frame ${best + 1} of ${frames.length} (score ${bestScore}, ${bestMagenta} push-arrow pixels)`);
  await browser.close();
})().catch((err) => { console.error(err); process.exit(1); });
