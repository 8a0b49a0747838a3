"""The rig protocol's JSON Schemas (docs/rig-protocol/) as the contract, checked with Python's
`jsonschema` (independent of the Rust types).

Usage:
  rig_schema.py check SCHEMA_DIR            -> JSON: the schema files, each a valid 2020-12
                                               schema with $id, title, additionalProperties false
  rig_schema.py validate SCHEMA_DIR FILE    -> FILE: JSON lines {"direction", "message", "valid"};
                                               JSON: per line whether the schema agrees
  rig_schema.py toy SCHEMA_DIR TOY_RIG [ARG...]
                                            -> drives examples/toy_rig.py (with ARGs) as a console
                                               would and validates every line both ways; JSON
                                               report
"""
import json
import os
import socket
import subprocess
import sys
import time

from jsonschema import Draft202012Validator


def load(schema_dir):
    out = {}
    for direction in ("to-rig", "from-rig"):
        d = os.path.join(schema_dir, direction)
        for name in sorted(os.listdir(d)):
            if name.endswith(".schema.json"):
                with open(os.path.join(d, name), encoding="utf-8") as f:
                    out[(direction, name[: -len(".schema.json")])] = json.load(f)
    return out


def validators(schema_dir):
    return {k: Draft202012Validator(s) for k, s in load(schema_dir).items()}


def check(schema_dir):
    problems = []
    schemas = load(schema_dir)
    ids = set()
    for (direction, ty), s in schemas.items():
        try:
            Draft202012Validator.check_schema(s)
        except Exception as e:  # noqa: BLE001 - report any schema error
            problems.append(f"{direction}/{ty}: not a valid schema: {e}")
        if s.get("$schema") != "https://json-schema.org/draft/2020-12/schema":
            problems.append(f"{direction}/{ty}: $schema is not 2020-12")
        if not s.get("$id") or s["$id"] in ids:
            problems.append(f"{direction}/{ty}: missing or duplicate $id")
        ids.add(s.get("$id"))
        if s.get("additionalProperties") is not False:
            problems.append(f"{direction}/{ty}: additionalProperties is not false")
        if s.get("properties", {}).get("type") != {"const": ty}:
            problems.append(f"{direction}/{ty}: `type` is not the constant {ty!r}")
        if not s.get("title") or not s.get("description"):
            problems.append(f"{direction}/{ty}: title or description missing")
    print(json.dumps({"schemas": sorted(f"{d}/{t}" for d, t in schemas), "problems": problems}))


def verdict(vals, direction, msg):
    """None if valid, else the first error's text."""
    ty = msg.get("type") if isinstance(msg, dict) else None
    v = vals.get((direction, ty))
    if v is None:
        return f"no schema for {direction}/{ty}"
    errors = sorted(v.iter_errors(msg), key=lambda e: list(e.path))
    return None if not errors else f"{list(errors[0].path)}: {errors[0].message}"


def validate(schema_dir, path):
    vals = validators(schema_dir)
    results = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            item = json.loads(line)
            err = verdict(vals, item["direction"], item["message"])
            results.append({"line": n, "type": item["message"].get("type"),
                            "direction": item["direction"], "expected_valid": item["valid"],
                            "valid": err is None, "error": err})
    print(json.dumps(results))


class Console:
    """A console written by hand, recording every line both ways."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.buf = b""
        self.sent, self.received = [], []

    def send(self, msg):
        self.sent.append(msg)
        self.sock.sendall((json.dumps(msg) + "\n").encode())

    def send_raw(self, data):
        self.sock.sendall(data)

    def recv(self):
        while b"\n" not in self.buf:
            data = self.sock.recv(1 << 20)
            if not data:
                raise EOFError("the toy rig closed the connection")
            self.buf += data
        line, self.buf = self.buf.split(b"\n", 1)
        # strict: the toy must never write NaN or infinities
        msg = json.loads(line, parse_constant=lambda t: (_ for _ in ()).throw(ValueError(t)))
        self.received.append(msg)
        return msg

    def until(self, pred, limit_s=20):
        end = time.monotonic() + limit_s
        while time.monotonic() < end:
            m = self.recv()
            if pred(m):
                return m
        raise TimeoutError("no such message from the toy rig")


def toy(schema_dir, toy_path, extra=()):
    vals = validators(schema_dir)
    proc = subprocess.Popen([sys.executable, toy_path, "--port", "0", "--cycle", "0.4", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        first = proc.stdout.readline().split()
        port = int(first[1].rsplit(":", 1)[1])
        c = Console(port)
        c.send({"type": "hello", "protocol": 1, "client": "rig_schema.py"})
        c.until(lambda m: m["type"] == "hello")
        c.send({"type": "swing", "id": 1, "impact_p_m": 0.7, "joint_velocity_rad_s": 1.5})
        c.until(lambda m: m["type"] == "error" and m["code"] == "not_armed")
        c.send({"type": "arm"})
        c.until(lambda m: m["type"] == "armed")
        c.send({"type": "swing", "id": 2, "impact_p_m": 0.7, "joint_velocity_rad_s": 1.5,
                "noise_seed": 5})
        c.until(lambda m: m["type"] == "result" and m["id"] == 2)
        c.send({"type": "swing", "id": 3, "impact_p_m": 2.0, "joint_velocity_rad_s": 1.5})
        c.until(lambda m: m["type"] == "error" and m.get("id") == 3)
        c.send_raw(b'{"type":"swing","id":4,"impact_p_m":NaN,"joint_velocity_rad_s":1}\n')
        c.until(lambda m: m["type"] == "error" and m["code"] == "bad_message")
        c.send_raw(b"garbage\n")
        c.until(lambda m: m["type"] == "error" and m["code"] == "bad_json")
        c.send({"type": "heartbeat", "time_s": 1.0})
        c.send({"type": "swing", "id": 5, "impact_p_m": 0.6, "joint_velocity_rad_s": 1.5})
        c.until(lambda m: m["type"] == "samples" and m["id"] == 5)
        c.send({"type": "stop", "id": 5})
        c.until(lambda m: m["type"] == "stopped" and m.get("id") == 5)
        c.until(lambda m: m["type"] == "heartbeat")
        c.send({"type": "disarm"})
        c.until(lambda m: m["type"] == "disarmed")
    finally:
        proc.kill()
        proc.wait()
    bad = []
    for direction, msgs in (("to-rig", c.sent), ("from-rig", c.received)):
        for m in msgs:
            err = verdict(vals, direction, m)
            if err:
                bad.append({"direction": direction, "message": m, "error": err})
    counts = {}
    for m in c.received:
        counts[m["type"]] = counts.get(m["type"], 0) + 1
    print(json.dumps({"received": counts, "sent": len(c.sent), "invalid": bad,
                      "messages": c.received}))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "check":
        check(sys.argv[2])
    elif cmd == "validate":
        validate(sys.argv[2], sys.argv[3])
    elif cmd == "toy":
        toy(sys.argv[2], sys.argv[3], sys.argv[4:])
    else:
        raise SystemExit(__doc__)
