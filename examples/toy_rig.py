#!/usr/bin/env python3
"""A toy hitter rig that speaks the swinglab rig protocol (docs/rig-protocol.md), version 1.

Standard library only. It is the starting point for a lab's own driver: keep the protocol part
(framing, checks, the state machine, heartbeats, stop) and replace `ToyHitter.measure` with
your robot: command the swing, read the torque sensor and the joint encoder, return the samples.

    python3 examples/toy_rig.py [--host 127.0.0.1] [--port 7070] [--token-file FILE]
                                [--cycle 2.0] [--name toy-hitter] [--arrays json|f64le]

The first line on stdout is `listening tcp://HOST:PORT` (`--port 0` picks a free port).
Then, in another terminal:

    swinglab --rig tcp://127.0.0.1:7070                      # the console
    swinglab run profiles/scripts/wood-rod.swl --rig tcp://127.0.0.1:7070

The toy signal: after contact, the torque is a slow mode (9 Hz, below the console's cut-off)
plus a fast one (80 Hz) whose amplitude grows with the distance of the impact point from a toy
sweet spot at 0.70 m; the joint angle ramps at the commanded velocity with a small 80 Hz ripple
of the same amplitude. So the console's search converges towards 0.70 m.
"""

import argparse
import base64
import hmac
import json
import math
import random
import socket
import struct
import sys
import threading
import time
import unicodedata

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 16 * 1024 * 1024  # protocol::MAX_LINE_BYTES
MAX_SAMPLES = 1_000_000  # protocol::MAX_SAMPLES
MAX_NOISE_SEED = 2**53 - 1
HEARTBEAT_PERIOD_S = 0.5  # declared in our hello; the console beats at the same period
HEARTBEAT_TIMEOUT_PERIODS = 4  # silence for this many periods: the console is gone
HELLO_TIMEOUT_S = 5.0  # a connection that does not say hello is dropped
CHUNK_S = 0.05  # length of one streamed `samples` chunk

CONSOLE_TYPES = {
    # type: (required fields, optional fields)
    "hello": ({"protocol", "client"}, {"token"}),
    "arm": (set(), set()),
    "disarm": (set(), set()),
    "swing": ({"id", "impact_p_m", "joint_velocity_rad_s"}, {"noise_seed"}),
    "throw": ({"id", "dt_s", "torque_nm", "release_x_m"}, {"noise_seed"}),
    "stop": (set(), {"id"}),
    "heartbeat": (set(), {"time_s"}),
    "error": ({"code", "text"}, {"id"}),
}


class Refused(Exception):
    """A message we answer with an `error` frame."""

    def __init__(self, code, text, msg_id=None):
        super().__init__(text)
        self.code, self.text, self.id = code, text, msg_id


def _reject_constant(token):
    # json.loads accepts NaN/Infinity by default; the protocol does not
    raise ValueError(f"`{token}` is not a JSON number: every number must be finite")


def decode(line):
    """One line -> a checked message dict, or Refused with the protocol's error code."""
    try:
        msg = json.loads(line, parse_constant=_reject_constant)
    except ValueError as e:
        code = "bad_message" if "not a JSON number" in str(e) else "bad_json"
        raise Refused(code, f"not JSON: {e}")
    if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
        raise Refused("bad_json", "expected a JSON object with a string `type`")
    msg_id = msg.get("id") if isinstance(msg.get("id"), int) else None
    kind = msg["type"]
    if kind not in CONSOLE_TYPES:
        raise Refused("unknown_type", f"unknown message type `{kind[:40]}`: expected one of "
                      + ", ".join(CONSOLE_TYPES), msg_id)
    required, optional = CONSOLE_TYPES[kind]
    fields = set(msg) - {"type"}
    if required - fields:
        raise Refused("bad_message", f"`{kind}`: missing {sorted(required - fields)}", msg_id)
    if fields - required - optional:
        raise Refused("bad_message", f"`{kind}`: unknown {sorted(fields - required - optional)}",
                      msg_id)
    for k, v in msg.items():
        if k == "id" and not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            raise Refused("bad_message", f"`{kind}`: id must be an integer >= 0", msg_id)
        if isinstance(v, float) and not math.isfinite(v):
            raise Refused("bad_message", f"`{kind}`: {k} must be finite", msg_id)
    if kind == "swing":
        for k in ("impact_p_m", "joint_velocity_rad_s"):
            if not isinstance(msg[k], (int, float)) or isinstance(msg[k], bool):
                raise Refused("bad_message", f"`swing`: {k} must be a number", msg_id)
        seed = msg.get("noise_seed", 0)
        if not (isinstance(seed, int) and 0 <= seed <= MAX_NOISE_SEED):
            raise Refused("bad_message", "`swing`: noise_seed must be an integer 0..2^53-1",
                          msg_id)
    return msg


def encode(msg):
    # allow_nan=False: a NaN raises here instead of reaching the console as `NaN`
    return (json.dumps(msg, allow_nan=False, separators=(",", ":")) + "\n").encode()


def samples(xs, arrays):
    """One sample array as sent: a JSON array of numbers, or (`f64le`) the doubles'
    little-endian bytes in base64: exact, about half the size, and fast for the console to read
    (worth it from a few thousand samples a message)."""
    if arrays == "f64le":
        if not all(math.isfinite(x) for x in xs):
            raise ValueError("a non-finite sample")  # as allow_nan=False does for numbers
        return {"f64le": base64.b64encode(struct.pack(f"<{len(xs)}d", *xs)).decode("ascii")}
    return list(xs)


class ToyHitter:
    """The robot. Replace `measure` (and the limits) with your own."""

    def __init__(self, name, cycle_s, arrays="json"):
        self.name = name
        self.cycle_s = cycle_s
        self.arrays = arrays  # how sample arrays are sent: "json" or "f64le"
        self.rate_hz = 5000.0
        self.impact_p_m = [0.5, 0.9]  # reachable impact points from the handle end, m
        self.joint_velocity_rad_s = 4.0  # largest joint velocity, rad/s

    def hello(self, clock_s):
        return {
            "type": "hello", "protocol": PROTOCOL_VERSION, "name": self.name, "kind": "hitter",
            "simulated": True, "sensor_rate_hz": self.rate_hz,
            "limits": {"impact_p_m": self.impact_p_m,
                       "joint_velocity_rad_s": self.joint_velocity_rad_s},
            "measures": ["torque_nm", "angle_rad"],
            "time_s": clock_s, "heartbeat_period_s": HEARTBEAT_PERIOD_S,
        }

    def check(self, cmd):
        lo, hi = self.impact_p_m
        if not lo <= cmd["impact_p_m"] <= hi:
            raise Refused("out_of_limits", f"impact point p = {cmd['impact_p_m']} m is outside "
                          f"rig `{self.name}`'s reach [{lo}, {hi}] m", cmd["id"])
        if abs(cmd["joint_velocity_rad_s"]) > self.joint_velocity_rad_s:
            raise Refused("out_of_limits", f"joint velocity {cmd['joint_velocity_rad_s']} rad/s "
                          f"exceeds rig `{self.name}`'s limit {self.joint_velocity_rad_s} rad/s",
                          cmd["id"])

    def measure(self, cmd, impact_time_s):
        """The samples of one swing: (t0_s, torque_nm, angle_rad), sample i at t0 + i/rate."""
        rng = random.Random(cmd.get("noise_seed", cmd["id"]))
        p, w = cmd["impact_p_m"], cmd["joint_velocity_rad_s"]
        before_s, after_s = 0.01, 0.15
        n = int(round((before_s + after_s) * self.rate_hz))
        t0 = impact_time_s - before_s
        fast = 0.02 + 1.5 * abs(p - 0.70)  # the toy sweet spot at 0.70 m
        torque, angle = [], []
        for i in range(n):
            t = i / self.rate_hz - before_s  # time since contact
            c = 0.0
            if t >= 0:
                c = w * (0.5 * math.sin(2 * math.pi * 9.0 * t) * math.exp(-t / 0.2)
                         + fast * math.sin(2 * math.pi * 80.0 * t) * math.exp(-t / 0.05))
            torque.append(c + rng.gauss(0.0, 0.003))
            ripple = 1e-4 * fast * math.sin(2 * math.pi * 80.0 * t) if t >= 0 else 0.0
            angle.append(w * t + ripple + rng.gauss(0.0, 1.7e-6))
        return t0, torque, angle


class Connection:
    def __init__(self, rig, sock, peer, token, start):
        self.rig, self.sock, self.peer, self.token, self.start = rig, sock, peer, token, start
        self.lock = threading.Lock()
        self.open = True
        self.greeted = False
        self.armed = False
        self.motion = None  # the thread of the running motion
        # a motion runs: cleared *before* its last frame goes out, so the console's next swing,
        # sent the moment it reads the result, never finds the rig busy
        self.in_motion = False
        self.halted = False  # the last motion ended with its own `stopped`
        self.stop = threading.Event()
        self.last_rx = time.monotonic()
        self.connected_at = time.monotonic()

    def clock(self):
        return time.monotonic() - self.start

    def send(self, msg):
        data = encode(msg)
        with self.lock:
            if not self.open:
                return
            try:
                self.sock.sendall(data)
            except OSError:
                self.close("write failed")

    def error(self, code, text, msg_id=None):
        msg = {"type": "error", "code": code, "text": text}
        if msg_id is not None:
            msg["id"] = msg_id
        self.send(msg)

    def close(self, why):
        if self.open:
            self.open = False
            self.stop.set()
            log(f"console {self.peer}: closed ({why})")
            try:
                self.sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def lines(self):
        """Lines of at most MAX_LINE_BYTES; a longer one is skipped and reported."""
        buf = b""
        skipping = 0
        while self.open:
            try:
                data = self.sock.recv(65536)
            except OSError:
                return
            if not data:
                return
            self.last_rx = time.monotonic()
            buf += data
            while True:
                nl = buf.find(b"\n")
                if nl < 0:
                    if skipping or len(buf) > MAX_LINE_BYTES:
                        skipping += len(buf)
                        buf = b""
                    break
                line, buf = buf[:nl], buf[nl + 1:]
                if skipping or len(line) > MAX_LINE_BYTES:
                    yield ("too_long", skipping + len(line))
                    skipping = 0
                    continue
                yield ("line", line)

    def heartbeats(self):
        next_beat = time.monotonic()
        while self.open:
            time.sleep(0.05)
            now = time.monotonic()
            if not self.greeted:
                if now - self.connected_at > HELLO_TIMEOUT_S:
                    self.error("not_ready", f"no `hello` within {HELLO_TIMEOUT_S} s")
                    self.close("no hello")
                continue
            if now - self.last_rx > HEARTBEAT_TIMEOUT_PERIODS * HEARTBEAT_PERIOD_S:
                self.close("the console fell silent")
                return
            if now >= next_beat:
                self.send({"type": "heartbeat", "time_s": self.clock()})
                next_beat = max(next_beat + HEARTBEAT_PERIOD_S, now)

    def swing(self, cmd):
        start = self.clock()
        duration = self.rig.cycle_s
        self.send({"type": "accepted", "id": cmd["id"], "time_s": start, "duration_s": duration})
        impact = start + duration / 2
        t0, torque, angle = self.rig.measure(cmd, impact)
        per_chunk = max(1, int(round(CHUNK_S * self.rig.rate_hz)))
        i = 0
        while True:
            # the next chunk ends at t0 + j/rate; the cycle ends at start + duration
            j = min(i + per_chunk, len(torque))
            until = t0 + j / self.rig.rate_hz if i < len(torque) else start + duration
            if self.stop.wait(max(0.0, until - self.clock())) or not self.open:
                self.in_motion = False
                self.halted = True
                self.send({"type": "stopped", "id": cmd["id"], "time_s": self.clock()})
                return
            if i >= len(torque):
                break
            self.send({"type": "samples", "id": cmd["id"], "t0_s": t0 + i / self.rig.rate_hz,
                       "rate_hz": self.rig.rate_hz,
                       "channels": {"torque_nm": samples(torque[i:j], self.rig.arrays),
                                    "angle_rad": samples(angle[i:j], self.rig.arrays)}})
            i = j
        self.in_motion = False
        self.send({"type": "result", "id": cmd["id"], "time_s": self.clock(),
                   "swing": {"t0_s": t0, "rate_hz": self.rig.rate_hz, "impact_time_s": impact,
                             "torque_nm": samples(torque, self.rig.arrays),
                             "angle_rad": samples(angle, self.rig.arrays)}})

    def moving(self):
        return self.in_motion

    def handle(self, msg):
        kind = msg["type"]
        if kind == "error":
            log(f"console {self.peer} refused a line of ours: {msg['code']}: {msg['text']}")
            return
        if not self.greeted:
            if kind != "hello":
                raise Refused("not_ready", f"`{kind}` before `hello`", msg.get("id"))
            if msg["protocol"] != PROTOCOL_VERSION:
                self.error("version", f"this rig speaks protocol version {PROTOCOL_VERSION}, "
                           f"the console {msg['protocol']}")
                return self.close("protocol version")
            given = msg.get("token")
            if self.token is not None and not (
                    isinstance(given, str)
                    and hmac.compare_digest(given.encode(), self.token.encode())):
                self.error("unauthorized", "wrong or missing token")
                return self.close("unauthorized")
            self.greeted = True
            log(f"console {self.peer}: hello from `{msg['client']}`")
            return self.send(self.rig.hello(self.clock()))
        if kind == "hello":
            raise Refused("not_ready", "a second `hello`: ignored")
        if kind == "heartbeat":
            return
        if kind == "stop":
            was_moving = self.moving()
            self.stop.set()
            if self.motion is not None:
                self.motion.join()  # a running motion answers `stopped` with its id
            self.stop.clear()
            if was_moving and self.halted:
                return None
            # idle (or the motion ended with its result just before): confirm all the same
            return self.send({"type": "stopped", "time_s": self.clock(), **(
                {"id": msg["id"]} if "id" in msg else {})})
        if kind in ("arm", "disarm"):
            if kind == "disarm" and self.motion is not None:
                self.stop.set()
                self.motion.join()
                self.stop.clear()
            self.armed = kind == "arm"
            return self.send({"type": "armed" if self.armed else "disarmed",
                              "time_s": self.clock()})
        if kind == "throw":
            raise Refused("out_of_limits", f"rig `{self.rig.name}` is a hitter: it does not throw",
                          msg["id"])
        # swing
        if not self.armed:
            raise Refused("not_armed", "the rig is disarmed: send `arm` first", msg["id"])
        if self.moving():
            raise Refused("busy", "a motion is running: wait for its result, or `stop` it",
                          msg["id"])
        self.rig.check(msg)
        if self.motion is not None:
            self.motion.join()  # its last frame is out; the thread is ending
        self.in_motion = True
        self.halted = False
        self.motion = threading.Thread(target=self.swing, args=(msg,), daemon=True)
        self.motion.start()

    def serve(self):
        threading.Thread(target=self.heartbeats, daemon=True).start()
        for kind, item in self.lines():
            if kind == "too_long":
                self.error("too_long", f"line of {item} bytes, at most {MAX_LINE_BYTES} accepted")
                continue
            try:
                text = item.decode("utf-8")
            except UnicodeDecodeError:
                self.error("bad_json", "line is not UTF-8")
                continue
            try:
                msg = decode(text)
                self.handle(msg)
            except Refused as r:
                if text.lstrip().startswith('{"type":"error"'):
                    continue  # never answer an error with an error
                self.error(r.code, r.text, r.id)
        self.close("the console closed the connection")
        if self.motion is not None:
            self.motion.join()


def log(text):
    print(f"toy rig: {text}", file=sys.stderr, flush=True)


def read_token(path, ap):
    """The shared secret of a --token-file: its content without surrounding whitespace, as
    `swinglab rig serve` reads it (an empty secret would let any console in)."""
    try:
        with open(path, encoding="utf-8") as f:
            token = f.read().strip()
    except (OSError, UnicodeDecodeError) as e:
        ap.error(f"cannot read the token file {path}: {e}")
    if not token:
        ap.error(f"token file {path}: expected a shared secret, found an empty file")
    if any(unicodedata.category(c) == "Cc" for c in token):
        ap.error(f"token file {path}: expected one line of text, found control characters "
                 "or several lines")
    return token


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=7070)
    ap.add_argument("--token-file")
    ap.add_argument("--cycle", type=float, default=2.0, help="seconds per swing cycle (>= 0.4)")
    ap.add_argument("--name", default="toy-hitter")
    ap.add_argument("--arrays", choices=["json", "f64le"], default="json",
                    help="sample arrays as JSON numbers or as base64 little-endian doubles")
    a = ap.parse_args()
    if a.name.strip().casefold() == "simulated":
        ap.error("--name: `SIMULATED` is reserved for the console's in-process rig (the console "
                 "refuses a hello with it)")
    if a.cycle < 0.4:
        ap.error("--cycle: expected at least 0.4 s (the record spans 0.16 s around mid-cycle)")
    token = None
    if a.token_file:
        token = read_token(a.token_file, ap)
    elif a.host not in ("127.0.0.1", "::1", "localhost"):
        ap.error("a rig reachable from the network requires --token-file")
    rig = ToyHitter(a.name, a.cycle, a.arrays)
    start = time.monotonic()
    srv = socket.create_server((a.host, a.port))
    host, port = srv.getsockname()[:2]
    print(f"listening tcp://{host}:{port}", flush=True)
    active = None
    while True:
        sock, peer = srv.accept()
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if active is not None and active.open:
            # one console at a time
            sock.sendall(encode({"type": "error", "code": "busy",
                                 "text": f"rig `{rig.name}` is in use by another console"}))
            sock.close()
            continue
        log(f"console {peer}: connected")
        active = Connection(rig, sock, peer, token, start)
        threading.Thread(target=active.serve, daemon=True).start()


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        pass
