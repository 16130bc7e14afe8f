#!/usr/bin/env python3
"""A hexapod controller emulator speaking PI's GCS 2.0 ASCII command set over TCP.

Written from PI's public GCS 2.0 command reference (the command descriptions and
the error table), not from any client's code. It binds 127.0.0.1 only.

What it models:
  * six axes X Y Z (mm) U V W (deg), travel limits per axis, plus a coupled
    workspace limit (sqrt(X^2 + Y^2) <= --workspace-radius-mm) that VMO? and
    MOV honour: a target inside every per-axis range can still be unreachable;
  * finite velocity: MOV starts a synchronised straight line at the platform
    velocity (VLS): linear axes at VLS mm/s, rotations at VLS deg/s, the
    slowest axis setting the duration; ONT? turns 1 --settle-s after the end;
  * HLT brakes within --halt-s (along the current line, never past its
    target), STP and the #24 byte stop at once; both leave
    error 10 ("stopped by command");
  * SVO (servo), FRF (referencing: takes --reference-s, #7 answers 0xB0
    meanwhile), SPI pivot (R S T, refused while moving: error 9), VLS/VLS?,
    MOV?, POS?, ONT?, SVO?, FRF?, SPI?, VMO?, ERR?, #5, #7, *IDN?;
  * errors: unknown command 2, syntax 1, unknown axis 15, out of limits 7,
    unreferenced or servo off 5, parameter out of range 17. A query that errs
    sends no reply (as the controller does); the client reads the code by ERR?.

Replies: one line per item, "X=1.2345000"; all lines but the last end in a
space before the LF.

The control port (second port) takes one line per request and answers one
line ("ok", or data), for tests: `drop` (close every client connection),
`freeze on|off` (stop answering without closing), `delay MS` (each reply
delayed), `error CODE` (an asynchronous controller error: motion stops),
`history` (every command received since `clear`, one per line, single bytes as
#5/#7/#24, then `end`), `history-t` (the same, each line prefixed by its
reception time on CLOCK_MONOTONIC in seconds), `clear`, `state` (positions and moving flag),
`connections` (clients connected so far).

  gcs_emulator.py --port 0 --port-file FILE   # FILE gets "<gcs port> <control port>"
"""
import argparse
import math
import socket
import sys
import threading
import time

AXES = ["X", "Y", "Z", "U", "V", "W"]
LINEAR = {"X", "Y", "Z"}
PIVOT = ["R", "S", "T"]
SINGLE = {0x05: "#5", 0x07: "#7", 0x18: "#24"}


class Hexapod:
    """The controller state; every method runs under self.lock."""

    def __init__(self, args):
        self.lock = threading.Lock()
        self.args = args
        self.limits = {"X": (-6, 6), "Y": (-6, 6), "Z": (-3, 3), "U": (-8, 8), "V": (-8, 8), "W": (-15, 15)}
        self.start = {a: 0.0 for a in AXES}
        self.target = {a: 0.0 for a in AXES}
        self.t0 = time.monotonic()
        self.duration = 0.0
        self.velocity = args.velocity
        self.pivot = {p: 0.0 for p in PIVOT}
        self.servo = {a: not args.servo_off for a in AXES}
        self.referenced = {a: not args.unreferenced for a in AXES}
        self.referencing_until = 0.0
        self.error = 0
        self.history = []
        self.delay_s = 0.0
        self.frozen = False

    # --- motion -----------------------------------------------------------
    def fraction(self, now):
        if self.duration <= 0:
            return 1.0
        return min(1.0, max(0.0, (now - self.t0) / self.duration))

    def position(self, now):
        f = self.fraction(now)
        return {a: self.start[a] + f * (self.target[a] - self.start[a]) for a in AXES}

    def moving(self, now):
        return now < self.t0 + self.duration or now < self.referencing_until

    def on_target(self, now):
        return not self.moving(now) and now >= self.t0 + self.duration + self.args.settle_s

    def rates(self, now):
        if not self.moving(now) or self.duration <= 0:
            return {a: 0.0 for a in AXES}
        return {a: (self.target[a] - self.start[a]) / self.duration for a in AXES}

    def begin(self, goal, now, duration=None):
        here = self.position(now)
        self.start = here
        self.target = dict(here)
        self.target.update(goal)
        if duration is None:
            span = max(abs(self.target[a] - here[a]) for a in AXES)
            duration = span / self.velocity if self.velocity > 0 else 0.0
        self.t0 = now
        self.duration = duration

    def halt(self, now, at_once):
        here = self.position(now)
        if at_once or not self.moving(now):
            self.start = here
            self.target = dict(here)
            self.duration = 0.0
            self.t0 = now
        else:
            # Brake over halt_s along the current line, never past its target.
            v = self.rates(now)
            h = self.args.halt_s
            left = (1.0 - self.fraction(now)) * self.duration
            h = min(h, 2.0 * left)
            self.begin({a: here[a] + 0.5 * v[a] * h for a in AXES}, now, duration=h)
        self.referencing_until = 0.0

    def reachable(self, goal):
        for a, v in goal.items():
            lo, hi = self.limits[a]
            if v < lo or v > hi:
                return False
        x = goal.get("X", self.target["X"])
        y = goal.get("Y", self.target["Y"])
        return math.hypot(x, y) <= self.args.workspace_radius_mm


class Controller:
    """Parses GCS lines for one client connection and runs them on the hexapod."""

    def __init__(self, hexapod):
        self.h = hexapod

    def fail(self, code):
        self.h.error = code
        return None

    def axis_values(self, args, allowed):
        if not args or len(args) % 2:
            return None, 1
        out = {}
        for name, value in zip(args[0::2], args[1::2]):
            if name not in allowed:
                return None, 15
            try:
                out[name] = float(value)
            except ValueError:
                return None, 1
            if not math.isfinite(out[name]):
                return None, 1
        return out, 0

    def axes_of(self, args, allowed):
        if not args:
            return list(allowed), 0
        for a in args:
            if a not in allowed:
                return None, 15
        return args, 0

    @staticmethod
    def lines(items):
        text = [f"{k}={v}" for k, v in items]
        return " \n".join(text) + "\n"

    def query_axes(self, args, value_of, allowed=AXES):
        axes, err = self.axes_of(args, allowed)
        if err:
            return self.fail(err)
        return self.lines((a, value_of(a)) for a in axes)

    def run(self, line):
        """Returns the reply text, or None when the command has no reply."""
        h, now = self.h, time.monotonic()
        if line == "#5":
            mask = 0
            if h.moving(now):
                v = h.rates(now)
                for i, a in enumerate(AXES):
                    if v[a] != 0 or now < h.referencing_until:
                        mask |= 1 << i
            return f"{mask:X}\n"
        if line == "#7":
            return ("\xb0" if now < h.referencing_until else "\xb1") + "\n"
        if line == "#24":
            h.halt(now, at_once=True)
            h.error = 10
            return None
        parts = line.split()
        if not parts:
            return None
        cmd, args = parts[0].upper(), parts[1:]
        handler = getattr(self, "cmd_" + cmd.replace("?", "_q").replace("*", "star_"), None)
        if handler is None:
            return self.fail(2)
        return handler(args, now)

    # --- set commands (no reply) -------------------------------------------
    def cmd_MOV(self, args, now):
        goal, err = self.axis_values(args, AXES)
        if err:
            return self.fail(err)
        if any(not self.h.servo[a] or not self.h.referenced[a] for a in AXES) or now < self.h.referencing_until:
            return self.fail(5)
        if not self.h.reachable(goal):
            return self.fail(7)
        self.h.begin(goal, now)
        return None

    def cmd_HLT(self, args, now):
        axes, err = self.axes_of(args, AXES)
        if err:
            return self.fail(err)
        self.h.halt(now, at_once=False)
        self.h.error = 10
        return None

    def cmd_STP(self, args, now):
        self.h.halt(now, at_once=True)
        self.h.error = 10
        return None

    def cmd_VLS(self, args, now):
        try:
            v = float(args[0]) if len(args) == 1 else None
        except ValueError:
            v = None
        if v is None or not math.isfinite(v):
            return self.fail(1)
        if v <= 0 or v > self.h.args.max_velocity:
            return self.fail(17)
        self.h.velocity = v
        return None

    def cmd_SPI(self, args, now):
        values, err = self.axis_values(args, PIVOT)
        if err:
            return self.fail(err)
        if self.h.moving(now):
            return self.fail(9)
        self.h.pivot.update(values)
        return None

    def cmd_SVO(self, args, now):
        values, err = self.axis_values(args, AXES)
        if err:
            return self.fail(err)
        if any(v not in (0.0, 1.0) for v in values.values()):
            return self.fail(17)
        for a, v in values.items():
            self.h.servo[a] = v == 1.0
        if not all(self.h.servo.values()):
            self.h.halt(now, at_once=True)
        return None

    def cmd_FRF(self, args, now):
        axes, err = self.axes_of(args, AXES)
        if err:
            return self.fail(err)
        if not all(self.h.servo.values()):
            return self.fail(5)
        # A hexapod references all struts together and ends at the zero pose.
        self.h.begin({a: 0.0 for a in AXES}, now, duration=self.h.args.reference_s)
        self.h.referencing_until = now + self.h.args.reference_s
        for a in AXES:
            self.h.referenced[a] = True
        return None

    # --- queries --------------------------------------------------------------
    def cmd_ERR_q(self, args, now):
        code, self.h.error = self.h.error, 0
        return f"{code}\n"

    def cmd_POS_q(self, args, now):
        p = self.h.position(now)
        return self.query_axes(args, lambda a: f"{p[a]:.7f}")

    def cmd_MOV_q(self, args, now):
        return self.query_axes(args, lambda a: f"{self.h.target[a]:.7f}")

    def cmd_ONT_q(self, args, now):
        on = self.h.on_target(now)
        return self.query_axes(args, lambda a: "1" if on else "0")

    def cmd_SVO_q(self, args, now):
        return self.query_axes(args, lambda a: "1" if self.h.servo[a] else "0")

    def cmd_FRF_q(self, args, now):
        return self.query_axes(args, lambda a: "1" if self.h.referenced[a] else "0")

    def cmd_SPI_q(self, args, now):
        return self.query_axes(args, lambda a: f"{self.h.pivot[a]:.7f}", PIVOT)

    def cmd_VLS_q(self, args, now):
        return f"{self.h.velocity:.7f}\n"

    def cmd_VMO_q(self, args, now):
        goal, err = self.axis_values(args, AXES)
        if err:
            return self.fail(err)
        return "1\n" if self.h.reachable(goal) else "0\n"

    def cmd_star_IDN_q(self, args, now):
        return "semvs GCS 2.0 hexapod emulator\n"


class Server:
    def __init__(self, args):
        self.hexapod = Hexapod(args)
        self.clients = []
        self.clients_lock = threading.Lock()
        self.connections = 0
        self.gcs = self.listen(args.port)
        self.control = self.listen(args.control_port)

    @staticmethod
    def listen(port):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen(8)
        return s

    def serve_client(self, conn):
        controller = Controller(self.hexapod)
        buf = b""
        try:
            while True:
                data = conn.recv(4096)
                if not data:
                    return
                for byte in data:
                    if not buf and byte in SINGLE:
                        self.execute(conn, controller, SINGLE[byte])
                    elif byte == 0x0A:
                        self.execute(conn, controller, buf.decode("ascii", "replace").strip())
                        buf = b""
                    else:
                        buf += bytes([byte])
        except OSError:
            return
        finally:
            with self.clients_lock:
                if conn in self.clients:
                    self.clients.remove(conn)
            conn.close()

    def execute(self, conn, controller, line):
        h = self.hexapod
        with h.lock:
            h.history.append((time.monotonic(), line))
            reply = controller.run(line)
            delay, frozen = h.delay_s, h.frozen
        if frozen or reply is None:
            return
        if delay > 0:
            time.sleep(delay)  # the configured slow reply
        conn.sendall(reply.encode("latin-1"))

    def accept_gcs(self):
        while True:
            conn, _ = self.gcs.accept()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self.clients_lock:
                self.clients.append(conn)
                self.connections += 1
            threading.Thread(target=self.serve_client, args=(conn,), daemon=True).start()

    def control_request(self, line):
        h = self.hexapod
        words = line.split()
        if not words:
            return "error empty request"
        op = words[0]
        if op == "drop":
            with self.clients_lock:
                for c in self.clients:
                    try:
                        c.shutdown(socket.SHUT_RDWR)
                    except OSError:
                        pass
            return "ok"
        with h.lock:
            now = time.monotonic()
            if op == "freeze" and len(words) == 2:
                h.frozen = words[1] == "on"
                return "ok"
            if op == "delay" and len(words) == 2:
                h.delay_s = float(words[1]) / 1000.0
                return "ok"
            if op == "error" and len(words) == 2:
                h.halt(now, at_once=True)
                h.error = int(words[1])
                return "ok"
            if op == "history":
                return "\n".join([line for _, line in h.history] + ["end"])
            if op == "history-t":
                return "\n".join([f"{t:.6f} {line}" for t, line in h.history] + ["end"])
            if op == "clear":
                h.history = []
                return "ok"
            if op == "state":
                p = h.position(now)
                return " ".join(f"{p[a]:.7f}" for a in AXES) + (" moving" if h.moving(now) else " still")
            if op == "connections":
                return str(self.connections)
        return "error unknown request " + op

    def serve_control(self, conn):
        with conn, conn.makefile("rw", encoding="latin-1", newline="\n") as f:
            for line in f:
                f.write(self.control_request(line.strip()) + "\n")
                f.flush()

    def accept_control(self):
        while True:
            conn, _ = self.control.accept()
            threading.Thread(target=self.serve_control, args=(conn,), daemon=True).start()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", type=int, default=50000, help="GCS port on 127.0.0.1 (0: any free port)")
    p.add_argument("--control-port", type=int, default=0, help="control port on 127.0.0.1 (0: any free port)")
    p.add_argument("--port-file", help="write '<gcs port> <control port>' here once listening")
    p.add_argument("--velocity", type=float, default=1.0, help="initial platform velocity VLS (mm/s, deg/s)")
    p.add_argument("--max-velocity", type=float, default=50.0, help="largest VLS accepted")
    p.add_argument("--workspace-radius-mm", type=float, default=5.5, help="coupled limit sqrt(X^2+Y^2)")
    p.add_argument("--settle-s", type=float, default=0.02, help="on target this long after the motion ends")
    p.add_argument("--halt-s", type=float, default=0.02, help="HLT braking time")
    p.add_argument("--reference-s", type=float, default=0.3, help="FRF duration")
    p.add_argument("--servo-off", action="store_true", help="start with the servo off")
    p.add_argument("--unreferenced", action="store_true", help="start unreferenced")
    args = p.parse_args()
    server = Server(args)
    ports = f"{server.gcs.getsockname()[1]} {server.control.getsockname()[1]}"
    if args.port_file:
        tmp = args.port_file + ".tmp"
        with open(tmp, "w") as f:
            f.write(ports + "\n")
        import os
        os.replace(tmp, args.port_file)
    print(f"gcs emulator listening on 127.0.0.1 ports {ports}", flush=True)
    threading.Thread(target=server.accept_control, daemon=True).start()
    server.accept_gcs()


if __name__ == "__main__":
    sys.exit(main())
