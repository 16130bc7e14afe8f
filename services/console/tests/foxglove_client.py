#!/usr/bin/env python3
"""A foxglove.websocket.v1 client written from the public spec, for the
console's service tests. Exit code 0 when every check passed; a failed check
prints what it saw and exits 1.

  --check auth      no token → handshake refused (401); wrong subprotocol
                    refused; the token → serverInfo with command access
  --check protocol  serverInfo, advertise (stage state, frame, supervisor
                    status), subscribe + decode stage states, the supervisor's
                    service (real replies), malformed / unknown / oversized
                    input refused with status errors, no token → view only
                    and service calls refused
"""
import argparse
import asyncio
import json
import struct
import sys
import time

import websockets

SUB = "foxglove.websocket.v1"


class CheckFailed(Exception):
    pass


def fail(msg):
    raise CheckFailed(msg)


def check(cond, msg):
    if not cond:
        fail(msg)
    print("ok:", msg, flush=True)


class Client:
    def __init__(self, ws):
        self.ws, self.channels, self.services, self.info = ws, {}, {}, None
        self.statuses, self.failures, self.responses, self.messages = [], [], {}, {}
        self.subs, self.next_sub, self.next_call = {}, 1, 1

    async def pump(self, until, timeout=20.0):
        """Reads messages until until() is true; fails after timeout seconds."""
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                raw = await asyncio.wait_for(self.ws.recv(), left)
            except asyncio.TimeoutError:
                return False
            self.handle(raw)
        return True

    def handle(self, raw):
        if isinstance(raw, str):
            m = json.loads(raw)
            op = m["op"]
            if op == "serverInfo":
                self.info = m
            elif op == "advertise":
                for c in m["channels"]:
                    self.channels[c["topic"]] = c
            elif op == "advertiseServices":
                for s in m["services"]:
                    self.services[s["name"]] = s
            elif op == "status":
                self.statuses.append(m)
            elif op == "serviceCallFailure":
                self.failures.append(m)
            return
        op = raw[0]
        if op == 1:
            sub, t_ns = struct.unpack_from("<IQ", raw, 1)
            self.messages.setdefault(self.subs.get(sub), []).append((t_ns, json.loads(raw[13:].decode())))
        elif op == 3:
            sid, cid, n = struct.unpack_from("<III", raw, 1)
            self.responses[cid] = (raw[13:13 + n].decode(), json.loads(raw[13 + n:].decode()))

    async def subscribe(self, topic):
        sid = self.next_sub
        self.next_sub += 1
        self.subs[sid] = topic
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": self.channels[topic]["id"]}]}))
        return sid

    async def call(self, name, request):
        cid = self.next_call
        self.next_call += 1
        body = json.dumps(request).encode()
        await self.ws.send(struct.pack("<BIII", 2, self.services[name]["id"], cid, 4) + b"json" + body)
        return cid


async def open_client(url):
    ws = await websockets.connect(url, subprotocols=[SUB], max_size=None, open_timeout=10)
    c = Client(ws)
    check(ws.subprotocol == SUB, "server selected " + SUB)
    await c.pump(lambda: c.info and c.channels and c.services)
    check(c.info is not None and "services" in c.info["capabilities"], "serverInfo with the services capability")
    return c


async def check_auth(base, token):
    try:
        await websockets.connect(base, subprotocols=[SUB], open_timeout=10)
        fail("a client without the token was accepted")
    except websockets.exceptions.InvalidStatusCode as e:
        check(e.status_code == 401, "no token: handshake refused with 401 (got %d)" % e.status_code)
    try:
        await websockets.connect(base + "?token=" + "0" * 32, subprotocols=[SUB], open_timeout=10)
        fail("a client with a wrong token was accepted")
    except websockets.exceptions.InvalidStatusCode as e:
        check(e.status_code == 401, "wrong token: handshake refused with 401")
    try:
        await websockets.connect(base + "?token=" + token, subprotocols=["other.v1"], open_timeout=10)
        fail("a client without the foxglove subprotocol was accepted")
    except websockets.exceptions.InvalidStatusCode as e:
        check(e.status_code == 400, "wrong subprotocol: handshake refused with 400")
    c = await open_client(base + "?token=" + token)
    check(c.info["metadata"]["access"] == "command", "the token grants command access")
    await c.ws.close()


async def expect_status_error(c, what, text):
    n = len(c.statuses)
    ok = await c.pump(lambda: any(s["level"] == 2 for s in c.statuses[n:]), 10)
    got = [s["message"] for s in c.statuses[n:]]
    check(ok and any(text in m for m in got), "%s refused with a status error containing %r (got %s)" % (what, text, got))


async def check_protocol(base, token):
    c = await open_client(base + "?token=" + token)
    for topic in ["/semvs/stage/state", "/semvs/imaging/frame", "/semvs/imaging/frame/compressed",
                  "/semvs/supervisor/status", "/semvs/health", "/semvs/servo/output", "/semvs/dfd/estimate"]:
        check(topic in c.channels, "advertised channel " + topic)
    st = c.channels["/semvs/stage/state"]
    schema = json.loads(st["schema"])
    check(st["encoding"] == "json" and schema["properties"]["pose"]["properties"]["x_um"]["type"] == "number",
          "stage state channel: json with a JSON Schema naming pose.x_um")
    for name in ["/semvs/supervisor", "/semvs/stage/command", "/semvs/stage/stop", "/semvs/autofocus"]:
        check(name in c.services, "advertised service " + name)

    sub = await c.subscribe("/semvs/stage/state")
    ok = await c.pump(lambda: len(c.messages.get("/semvs/stage/state", [])) >= 5, 20)
    states = c.messages.get("/semvs/stage/state", [])
    check(ok, "received 5 stage states (got %d)" % len(states))
    t_ns, s = states[-1]
    check(isinstance(s["pose"]["x_um"], float) and s["motion"].startswith("MOTION_") and t_ns > 1.6e18,
          "decoded a stage state: pose %s, motion %s" % (s["pose"], s["motion"]))
    seqs = [m["header"]["seq"] for _, m in states]
    check(seqs == sorted(seqs), "stage states arrive in order")
    await c.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [sub]}))

    # The supervisor's service: POSITION before any TEACH is refused by the
    # supervisor itself (its reply, relayed); ABORT with nothing running is answered.
    cid = await c.call("/semvs/supervisor", {"kind": "SUP_POSITION"})
    check(await c.pump(lambda: cid in c.responses, 30), "supervisor answered the POSITION call")
    enc, rep = c.responses[cid]
    check(enc == "json" and rep["status"]["code"] == "REPLY_REFUSED" and "no goal taught" in rep["status"]["message"],
          "supervisor refused POSITION before TEACH: %s" % rep["status"])
    cid = await c.call("/semvs/supervisor", {"kind": "SUP_ABORT"})
    check(await c.pump(lambda: cid in c.responses, 30), "supervisor answered the ABORT call: %s" % (c.responses.get(cid),))
    cid = await c.call("/semvs/supervisor", {"kind": "SUP_NOTHING"})
    check(await c.pump(lambda: any(f["callId"] == cid for f in c.failures), 10), "an unknown enum value fails the call")
    stop_sub = await c.subscribe("/semvs/stage/stop")
    cid = await c.call("/semvs/stage/stop", {"reason": "protocol test"})
    check(await c.pump(lambda: cid in c.responses and c.messages.get("/semvs/stage/stop"), 20),
          "stage stop call answered and the StageStop seen on its channel")
    check("protocol test" in c.messages["/semvs/stage/stop"][-1][1]["reason"], "the stop carries the reason")

    # Bad input: refused with status errors, the connection and the server live on.
    await c.ws.send("{\"op\": \"subscribe\", ")
    await expect_status_error(c, "malformed JSON", "malformed JSON")
    await c.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 99, "channelId": 4242}]}))
    await expect_status_error(c, "unknown channel", "unknown channel 4242")
    await c.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 98, "channelId": "x"}]}))
    await expect_status_error(c, "non-integer channel id", "channelId")
    await c.ws.send(json.dumps({"op": "subscribe", "pad": "x" * 100000}))
    await expect_status_error(c, "oversized message", "exceeds the limit")
    await c.ws.send(b"\x02\x01")
    await expect_status_error(c, "truncated binary", "shorter than its header")
    await c.ws.send(b"\x07abc")
    await expect_status_error(c, "unknown binary opcode", "opcode")
    await c.ws.send(struct.pack("<BIII", 2, 4242, 1, 4) + b"json{}")
    await expect_status_error(c, "unknown service", "unknown service")
    await c.ws.send(json.dumps({"op": "clientAdvertise"}))
    await expect_status_error(c, "unsupported op", "unsupported op")
    cid = await c.call("/semvs/supervisor", "not an object")
    check(await c.pump(lambda: any(f["callId"] == cid for f in c.failures), 10), "a non-object request fails the call")
    sub = await c.subscribe("/semvs/stage/state")
    n = len(c.messages.get("/semvs/stage/state", []))
    check(await c.pump(lambda: len(c.messages.get("/semvs/stage/state", [])) > n + 2, 10),
          "still served after the bad input")
    await c.ws.close()

    # No token (the server runs with --view-without-token): view only, commands refused.
    v = await open_client(base)
    check(v.info["metadata"]["access"] == "view", "no token: view-only access")
    await v.subscribe("/semvs/stage/state")
    check(await v.pump(lambda: v.messages.get("/semvs/stage/state"), 10), "a viewer receives stage states")
    cid = await v.call("/semvs/stage/stop", {"reason": "viewer"})
    check(await v.pump(lambda: any(f["callId"] == cid for f in v.failures), 10), "a viewer's command is refused")
    check("access token" in [f for f in v.failures if f["callId"] == cid][0]["message"], "the refusal names the token")
    check(cid not in v.responses, "no response to the refused command")
    await v.ws.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ws", required=True, help="ws://ADDR:PORT/ from the console's start line")
    ap.add_argument("--token", required=True)
    ap.add_argument("--check", choices=["auth", "protocol"], required=True)
    a = ap.parse_args()
    fn = check_auth if a.check == "auth" else check_protocol
    try:
        asyncio.run(asyncio.wait_for(fn(a.ws, a.token), 240))
    except (CheckFailed, asyncio.TimeoutError, OSError, websockets.exceptions.WebSocketException) as e:
        print("FAIL:", type(e).__name__, e, flush=True)
        sys.exit(1)
    print("all checks passed", flush=True)


if __name__ == "__main__":
    main()
