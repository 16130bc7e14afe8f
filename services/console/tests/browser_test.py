#!/usr/bin/env python3
"""The console page in headless Chromium (Debian's), driven over the DevTools
protocol: loads the page, sees the health table of every running service and a
live frame, clicks TEACH and POSITION (confirming the moves) and sees the run
converge, checks the layout at 1280x800 and on a tablet, and stops a moving
stage with STAGE STOP. Screenshots go to --shots. Exit 0 when every check
passed. Waits are on conditions with timeouts, never fixed sleeps."""
import argparse
import asyncio
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

import websockets

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1"]


class CheckFailed(Exception):
    pass


def fail(msg):
    raise CheckFailed(msg)


def check(cond, msg):
    if not cond:
        fail(msg)
    print("ok:", msg, flush=True)


class Cdp:
    def __init__(self, ws):
        self.ws, self.next_id, self.waiting, self.exceptions, self.console = ws, 0, {}, [], []
        self.reader = asyncio.create_task(self.read())

    async def read(self):
        async for raw in self.ws:
            m = json.loads(raw)
            if "id" in m and m["id"] in self.waiting:
                self.waiting.pop(m["id"]).set_result(m)
            elif m.get("method") == "Runtime.exceptionThrown":
                self.exceptions.append(m["params"]["exceptionDetails"])
            elif m.get("method") == "Runtime.consoleAPICalled":
                self.console.append(" ".join(str(a.get("value", a.get("description", ""))) for a in m["params"]["args"]))

    async def send(self, method, **params):
        self.next_id += 1
        fut = asyncio.get_running_loop().create_future()
        self.waiting[self.next_id] = fut
        await self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        m = await asyncio.wait_for(fut, 60)
        if "error" in m:
            fail("%s: %s" % (method, m["error"]))
        return m.get("result", {})

    async def eval(self, expr):
        r = await self.send("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            fail("evaluate %s: %s" % (expr, r["exceptionDetails"]))
        res = r["result"]
        if "unserializableValue" in res:  # CDP sends -0, NaN, ±Infinity this way (a stage at x = -0.0)
            return float(res["unserializableValue"].replace("Infinity", "inf"))
        return res.get("value")

    async def wait(self, expr, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            v = await self.eval(expr)
            if v:
                return v
            await asyncio.sleep(0.2)  # polling interval of the condition, not a synchronisation
        fail("timed out after %d s waiting for %s (%s)" % (timeout, what, expr))

    async def click(self, element_id):
        rect = await self.eval(
            "(() => { const e = document.getElementById(%r); e.scrollIntoView({block: 'center'});"
            " const r = e.getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2, !e.disabled]; })()" % element_id)
        check(rect[2], "button #%s is enabled" % element_id)
        for kind in ("mousePressed", "mouseReleased"):
            await self.send("Input.dispatchMouseEvent", type=kind, x=rect[0], y=rect[1], button="left", clickCount=1)

    async def shot(self, path):
        r = await self.send("Page.captureScreenshot", format="png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(r["data"]))
        print("screenshot:", path, flush=True)

    async def viewport(self, w, h, mobile):
        await self.send("Emulation.setDeviceMetricsOverride", width=w, height=h, deviceScaleFactor=1, mobile=mobile)
        await self.eval("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")


def start_chromium(exe, profile):
    proc = subprocess.Popen([exe] + CHROMIUM_FLAGS + ["--user-data-dir=" + profile, "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    port_file = os.path.join(profile, "DevToolsActivePort")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if os.path.exists(port_file):
            lines = open(port_file).read().split()
            if len(lines) >= 2:
                return proc, int(lines[0])
        if proc.poll() is not None:
            fail("chromium exited with %d" % proc.returncode)
        time.sleep(0.1)  # polling for the file chromium writes
    fail("chromium did not open its DevTools port")


async def confirm(cdp, shots, name):
    await cdp.wait("!document.getElementById('confirm').hidden", 10, "the confirmation dialog")
    if name:
        await cdp.shot(os.path.join(shots, name))
    await cdp.click("confirm-ok")
    await cdp.wait("document.getElementById('confirm').hidden", 10, "the dialog to close")


def final_reply(service, extra="true"):
    return ("(() => { const r = semvsState.replies.filter((m) => m.service === %r && m.final);"
            " return r.length > window.__seen_%s && (%s) ? r[r.length - 1] : null; })()"
            % (service, service.replace("/", "_"), extra))


async def run(args):
    profile = tempfile.mkdtemp(prefix="semvs-chromium-")
    proc, port = start_chromium(args.chromium, profile)
    try:
        targets = json.load(urllib.request.urlopen("http://127.0.0.1:%d/json/list" % port, timeout=10))
        page = [t for t in targets if t["type"] == "page"][0]
        async with websockets.connect(page["webSocketDebuggerUrl"], max_size=None) as ws:
            cdp = Cdp(ws)
            await cdp.send("Runtime.enable")
            await cdp.send("Page.enable")
            await cdp.viewport(1280, 800, False)
            await cdp.send("Page.navigate", url=args.url)
            await cdp.wait("window.semvsState && semvsState.connected && semvsState.mayCommand", 30, "the page to connect with command access")
            await steps(cdp, args)
            check(not cdp.exceptions, "no JavaScript exceptions on the page (%s)" % cdp.exceptions[:3])
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


async def steps(cdp, a):
    services = a.services.split(",")
    # Health table: every running service, alive and healthy.
    cond = " && ".join("(semvsState.health[%r] || {}).alive" % s for s in services)
    await cdp.wait(cond, 30, "every service in the health table")
    rows = await cdp.eval("[...document.querySelectorAll('#health-table tbody tr')].map((r) => [r.dataset.service, r.dataset.level])")
    for s in services:
        check(any(r[0] == s and r[1] in ("HEALTH_OK", "HEALTH_DEGRADED") for r in rows), "health table row for %s: %s" % (s, rows))

    # A live frame: grab one, see it painted (and not blank).
    await cdp.click("btn-grab")
    await cdp.wait("Number(document.getElementById('frame').dataset.frames) >= 1", 30, "a painted frame")
    spread = await cdp.eval("(() => { const c = document.getElementById('frame'); const d = c.getContext('2d')"
                            ".getImageData(0, 0, c.width, c.height).data; let lo = 255, hi = 0;"
                            " for (let i = 0; i < d.length; i += 4) { lo = Math.min(lo, d[i]); hi = Math.max(hi, d[i]); } return hi - lo; })()")
    check(spread > 20, "the frame shows the sample (grey spread %d)" % spread)
    await cdp.wait("document.getElementById('stage-motion').dataset.motion", 10, "the stage state")
    await cdp.shot(os.path.join(a.shots, "01-loaded-1280x800.png"))
    width = await cdp.eval("document.documentElement.scrollWidth")
    check(width <= 1280, "no horizontal scrolling at 1280x800 (scrollWidth %d)" % width)

    # TEACH (a move follows: confirmed), then POSITION from the default offset.
    await cdp.eval("window.__seen__semvs_supervisor = 0")
    await cdp.click("btn-teach")
    await confirm(cdp, a.shots, "02-confirm-teach.png")
    rep = await cdp.wait(final_reply("/semvs/supervisor"), 120, "the TEACH reply")
    check(rep["reply"]["status"]["code"] == "REPLY_OK", "TEACH succeeded: %s" % rep["reply"]["status"])
    await cdp.eval("window.__seen__semvs_supervisor = semvsState.replies.filter((m) => m.service === '/semvs/supervisor' && m.final).length")
    await cdp.click("btn-position")
    await confirm(cdp, a.shots, "")
    await cdp.wait("semvsState.supervisor && semvsState.supervisor.iteration > 0", 120, "iterations on the status channel")
    rep = await cdp.wait(final_reply("/semvs/supervisor"), 420, "the POSITION reply")
    r = rep["reply"]
    check(r["status"]["code"] == "REPLY_OK" and r["converged"],
          "POSITION converged in %s iterations, final error %s (%s)" % (r["iterations"], r["final_error"], r["status"]["message"]))
    fe = r["final_error"]
    check(abs(fe["x_um"]) < 0.5 and abs(fe["y_um"]) < 0.5 and abs(fe["z_um"]) < 10, "final error within 0.5 um, 0.5 um, 10 um")
    check(await cdp.eval("document.getElementById('sup-result').dataset.converged === 'true'"), "the page shows the run converged")
    check(await cdp.eval("Number(document.getElementById('error-image').dataset.frames) >= 1"), "|I - I*| painted")
    n = await cdp.eval("[semvsPlots.poseT.points[0].length, semvsPlots.i.points[0].length, semvsPlots.g.points[0].length, semvsPlots.vel.points[0].length]")
    check(min(n) > 5, "live plots fed: pose error, |I - I*|, G, velocities (%s points)" % n)
    await cdp.wait("document.querySelectorAll('#reports-list a').length >= 1", 20, "a run report in the list")
    href = await cdp.eval("document.querySelector('#reports-list a').href")
    status = await cdp.eval("fetch(%r).then((r) => r.status)" % href)
    check(status == 200, "the report link serves (%s → %d)" % (href, status))
    await cdp.shot(os.path.join(a.shots, "03-converged-1280x800.png"))
    lat = await cdp.eval("semvsState.latencies_ms.slice().sort((a, b) => a - b)")
    if lat:
        print("figure: frame stamp -> paint in the browser: n %d, p50 %.1f ms, p99 %.1f ms"
              % (len(lat), lat[len(lat) // 2], lat[min(len(lat) - 1, int(len(lat) * 0.99))]), flush=True)

    # A tablet (portrait), then back.
    await cdp.viewport(820, 1180, True)
    await cdp.shot(os.path.join(a.shots, "04-tablet-820x1180.png"))
    width = await cdp.eval("document.documentElement.scrollWidth")
    check(width <= 820, "no horizontal scrolling on the tablet (scrollWidth %d)" % width)
    await cdp.viewport(1280, 800, False)

    # STAGE STOP stops a moving stage: a 3 mm move (1.5 s at full speed), stopped early.
    x0 = await cdp.eval("semvsState.stage.pose.x_um")
    await cdp.eval("document.getElementById('mv-x').value = '3000'; window.__seen__semvs_stage_command ="
                   " semvsState.replies.filter((m) => m.service === '/semvs/stage/command' && m.final).length")
    await cdp.click("btn-move")
    await confirm(cdp, a.shots, "")
    await cdp.wait("semvsState.stage.motion === 'MOTION_MOVING'", 10, "the stage moving")
    await cdp.click("btn-stop")
    t_click = time.monotonic()
    await cdp.wait("semvsState.stage.motion !== 'MOTION_MOVING'", 5, "the stage to stop")
    stop_s = time.monotonic() - t_click
    await cdp.wait("semvsState.stage.motion === 'MOTION_SETTLED'", 10, "the stage to settle")
    x1 = await cdp.eval("semvsState.stage.pose.x_um")
    check(x1 - x0 < 2900, "the stage stopped short of the target: moved %.1f of 3000 um, stopped %.2f s after the click"
          % (x1 - x0, stop_s))
    rep = await cdp.wait(final_reply("/semvs/stage/command"), 10, "the move's final reply")
    check(rep["reply"]["phase"] == "STAGE_REPLY_ABORTED", "the move ended ABORTED (%s)" % rep["reply"]["phase"])
    await cdp.shot(os.path.join(a.shots, "05-stage-stopped-1280x800.png"))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--url", required=True, help="http://ADDR:PORT/?token=... from the console's start line")
    ap.add_argument("--shots", required=True, help="folder for the screenshots")
    ap.add_argument("--services", required=True, help="comma list of services expected in the health table")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    os.makedirs(a.shots, exist_ok=True)
    try:
        asyncio.run(run(a))
    except (CheckFailed, asyncio.TimeoutError, OSError, websockets.exceptions.WebSocketException) as e:
        print("FAIL:", type(e).__name__, e, flush=True)
        sys.exit(1)
    print("all checks passed", flush=True)


if __name__ == "__main__":
    main()
