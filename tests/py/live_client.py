"""An independent client of the Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`, on the
`websockets` package) that watches `swinglab run --live` and compares what it received with the
MCAP recording of the same run (Python's `mcap` reader).

Usage:
  live_client.py check BIN SCRIPT OUT.mcap [--state-topics T1,T2,...]
      Runs `BIN run SCRIPT --live 127.0.0.1:0 --live-wait 1 --record OUT.mcap`, connects as the
      one viewer it waits for, subscribes to every advertised channel, and reads until it holds
      as many messages as the finished recording. Then a second viewer joins (the run keeps
      serving while viewers are connected) and must receive, at once, the latest message of
      each state topic. Prints a JSON report; exit 1 on any difference.
  live_client.py bench BIN SCRIPT OUT.mcap [--viewer none,idle,stalled,reading] [--repeat N]
      Runs the session without --live (none), with --live and no viewer (idle), with one viewer
      that subscribes to everything and then stops reading (stalled), or with one that reads
      everything (reading; this Python reader's own CPU competes with the session), N rounds of
      the modes interleaved; prints each run's hits per second (from the times the hit lines
      appear on the run's stdout), the recording's hit count and exit status, then the median
      hits per second and CPU seconds (the run's, all threads) of each mode. Exit 1 if a run
      failed or recorded fewer hits than printed.
  live_client.py rig BIN SCRIPT OUT.mcap --rig-profile PROFILE
      Starts `BIN rig serve PROFILE --listen 127.0.0.1:0 --speed 1000 --live 127.0.0.1:0`,
      connects as a viewer and subscribes to every channel, then runs `BIN run SCRIPT --rig
      tcp://... --record OUT.mcap`. The rig's live `/rig/samples` and `/rig/result` must be the
      frames the console recorded on those topics (same order, same values), on the rig's clock
      (non-decreasing log times, each a frame's own time). Prints a JSON report; exit 1 on any
      difference.

The run's stderr line `live: serving ws://HOST:PORT ...` gives the port; `recorded FILE (...)`
says the recording is finished.
"""
import argparse
import asyncio
import json
import os
import re
import resource
import statistics
import struct
import subprocess
import sys
import threading
import time

from mcap.reader import make_reader
from websockets.asyncio.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 0x01
TIMEOUT_S = 120.0


class Run:
    """A `swinglab run` child whose stdout and stderr lines are collected with their times."""

    def __init__(self, argv):
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, text=True)
        self.err, self.out = [], []
        self.cond = threading.Condition()
        for stream, sink in ((self.proc.stderr, self.err), (self.proc.stdout, self.out)):
            threading.Thread(target=self._pump, args=(stream, sink), daemon=True).start()

    def _pump(self, stream, sink):
        for line in stream:
            with self.cond:
                sink.append((time.monotonic(), line.rstrip("\n")))
                self.cond.notify_all()
        with self.cond:
            sink.append((time.monotonic(), None))
            self.cond.notify_all()

    def wait_err(self, pattern, timeout=TIMEOUT_S):
        """The first stderr match of `pattern` (a regex), or raises with what was printed."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                for _, line in self.err:
                    if line is None:
                        raise SystemExit(f"run ended before `{pattern}`: {self.stderr_text()}")
                    m = rx.search(line)
                    if m:
                        return m
                left = deadline - time.monotonic()
                if left <= 0:
                    raise SystemExit(f"timed out waiting for `{pattern}`: {self.stderr_text()}")
                self.cond.wait(left)

    def has_err(self, pattern):
        rx = re.compile(pattern)
        with self.cond:
            return any(l is not None and rx.search(l) for _, l in self.err)

    def stderr_text(self):
        return "\n".join(l for _, l in self.err if l is not None)

    def finish(self, timeout=TIMEOUT_S):
        """Waits for the exit and for the end of both streams (their last lines read)."""
        code = self.proc.wait(timeout=timeout)
        with self.cond:
            while sum(1 for _, l in self.err + self.out if l is None) < 2:
                self.cond.wait(timeout)
        return code

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


class Viewer:
    """One connection: the channels advertised, the messages received in order."""

    def __init__(self, ws):
        self.ws = ws
        self.channels = {}  # channel id -> advertisement
        self.subscriptions = {}  # subscription id -> channel id
        self.messages = []  # (topic, log_time, payload bytes)
        self.server_info = None

    @classmethod
    async def open(cls, url, max_queue=None):
        kwargs = {"subprotocols": [SUBPROTOCOL], "max_size": None}
        if max_queue is not None:
            kwargs["max_queue"] = max_queue
        ws = await connect(url, **kwargs)
        if ws.subprotocol != SUBPROTOCOL:
            raise SystemExit(f"server chose subprotocol {ws.subprotocol!r}")
        return cls(ws)

    def handle(self, m):
        if isinstance(m, str):
            j = json.loads(m)
            op = j.get("op")
            if op == "serverInfo":
                self.server_info = j
            elif op == "advertise":
                for c in j["channels"]:
                    self.channels[c["id"]] = c
                return "advertise"
            elif op == "status" and j.get("level", 0) >= 2:
                raise SystemExit(f"server error status: {j}")
            return op
        if m[0] != OP_MESSAGE_DATA:
            return "binary"
        _, sub, log_time = struct.unpack_from("<BIQ", m)
        topic = self.channels[self.subscriptions[sub]]["topic"]
        self.messages.append((topic, log_time, bytes(m[13:])))
        return "message"

    async def subscribe_all(self):
        """Reads until the channels are advertised, then subscribes to every one of them."""
        while not self.channels:
            self.handle(await asyncio.wait_for(self.ws.recv(), TIMEOUT_S))
        subs = []
        for i, cid in enumerate(sorted(self.channels), start=1):
            self.subscriptions[i] = cid
            subs.append({"id": i, "channelId": cid})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def read_until(self, n, timeout=TIMEOUT_S):
        deadline = time.monotonic() + timeout
        while len(self.messages) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise SystemExit(f"received {len(self.messages)} of {n} messages")
            self.handle(await asyncio.wait_for(self.ws.recv(), left))


def read_mcap(path):
    """Messages in file order, and each topic's channel and schema."""
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        channels = {}
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            channels[ch.topic] = {"encoding": ch.message_encoding, "schemaName": sc.name,
                                  "schemaEncoding": sc.encoding, "schema": sc.data.decode()}
        msgs = []
        for _, channel, message in r.iter_messages(log_time_order=False):
            if message.publish_time != message.log_time:
                raise SystemExit(f"publish_time != log_time on {channel.topic}")
            msgs.append((channel.topic, message.log_time, bytes(message.data)))
    return msgs, channels


def first_difference(a, b):
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return {"index": i, "live": [x[0], x[1], x[2][:200].decode(errors="replace")],
                    "mcap": [y[0], y[1], y[2][:200].decode(errors="replace")]}
    if len(a) != len(b):
        return {"index": min(len(a), len(b)), "live_len": len(a), "mcap_len": len(b)}
    return None


def run_argv(a, viewer=True, live=True):
    argv = [a.bin, "run", a.script, "--record", a.out]
    if viewer:
        argv += ["--live", "127.0.0.1:0", "--live-wait", "1"]
    elif live:
        argv += ["--live", "127.0.0.1:0"]
    return argv


async def check(a):
    run = Run(run_argv(a))
    try:
        return await check_run(a, run)
    except BaseException:
        print("swinglab's stderr:\n" + run.stderr_text(), file=sys.stderr)
        raise
    finally:
        run.kill()


async def check_run(a, run):
    url = run.wait_err(r"live: serving (ws://\S+)").group(1)
    v = await Viewer.open(url)
    await v.subscribe_all()
    # read while the session runs; the finished recording tells how many messages there are
    mcap_msgs = mcap_channels = None
    deadline = time.monotonic() + TIMEOUT_S
    while mcap_msgs is None or len(v.messages) < len(mcap_msgs):
        if time.monotonic() > deadline:
            raise SystemExit(f"received {len(v.messages)} messages, the recording has "
                             f"{None if mcap_msgs is None else len(mcap_msgs)}")
        try:
            v.handle(await asyncio.wait_for(v.ws.recv(), 0.1))
        except asyncio.TimeoutError:
            pass
        if mcap_msgs is None and run.has_err(r"^recorded "):
            mcap_msgs, mcap_channels = read_mcap(a.out)

    # A viewer joining now gets the latest state at once.
    state_topics = [t for t in a.state_topics.split(",") if t]
    # the latest of each state topic since the profile last changed (a new profile's
    # header makes the old profile's fit and solution stale)
    expected_join, profile = {}, None
    for topic, t, data in mcap_msgs:
        if topic == "/session":
            s = json.loads(data)
            key = (s["profile_kind"], s["profile_path"])
            if key != profile:
                expected_join, profile = {}, key
        if topic in state_topics:
            expected_join[topic] = (topic, t, data)
    late = await Viewer.open(url)
    await late.subscribe_all()
    await late.read_until(len(expected_join), timeout=30)
    join_ok = sorted(late.messages) == sorted(expected_join.values())

    advertised = {c["topic"]: {k: c.get(k) for k in
                               ("encoding", "schemaName", "schemaEncoding", "schema")}
                  for c in v.channels.values()}
    schema_diffs = {t: {"live": advertised.get(t), "mcap": c}
                    for t, c in mcap_channels.items() if advertised.get(t) != c}
    await late.ws.close()
    await v.ws.close()
    code = run.finish()
    counts = {}
    for topic, _, _ in v.messages:
        counts[topic] = counts.get(topic, 0) + 1
    times = [t for _, t, _ in v.messages]
    report = {
        "run_exit": code,
        "live_messages": len(v.messages),
        "mcap_messages": len(mcap_msgs),
        "first_difference": first_difference(v.messages, mcap_msgs),
        "counts": counts,
        "advertised_topics": sorted(advertised),
        "schema_differences": schema_diffs,
        "log_times_non_decreasing": all(x <= y for x, y in zip(times, times[1:])),
        "last_log_time_ns": times[-1] if times else None,
        "join_received": [[t, lt] for t, lt, _ in late.messages],
        "join_expected": sorted([t, lt] for t, lt, _ in expected_join.values()),
        "join_equal": join_ok,
        "server_name": (v.server_info or {}).get("name"),
        "stderr": run.stderr_text(),
    }
    print(json.dumps(report))
    ok = (code == 0 and report["first_difference"] is None and not schema_diffs and join_ok)
    return 0 if ok else 1


def same_frame(x, y, rel=1e-12):
    """Equal JSON values, floats to `rel` (a frame is parsed and written again on the way)."""
    if isinstance(x, dict) and isinstance(y, dict):
        return x.keys() == y.keys() and all(same_frame(x[k], y[k], rel) for k in x)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(same_frame(p, q, rel) for p, q in zip(x, y))
    if isinstance(x, (int, float)) and isinstance(y, (int, float)) \
            and not isinstance(x, bool) and not isinstance(y, bool):
        return x == y or abs(x - y) <= rel * max(abs(x), abs(y))
    return x == y


async def rig_check(a):
    serve = Run([a.bin, "rig", "serve", a.rig_profile, "--listen", "127.0.0.1:0",
                 "--speed", "1000", "--live", "127.0.0.1:0"])
    run = None
    try:
        url = serve.wait_err(r"live: serving (ws://\S+)").group(1)
        deadline = time.monotonic() + TIMEOUT_S
        with serve.cond:
            while not serve.out:
                serve.cond.wait(max(0.0, deadline - time.monotonic()))
        rig = serve.out[0][1].split()[-1]
        v = await Viewer.open(url)
        await v.subscribe_all()
        run = Run([a.bin, "run", a.script, "--rig", rig, "--record", a.out])
        code = run.finish()
        mcap_msgs, _ = read_mcap(a.out)
        raw = [(t, json.loads(d)) for t, _, d in mcap_msgs if t in ("/rig/samples", "/rig/result")]
        deadline = time.monotonic() + TIMEOUT_S
        live = lambda: [(t, lt, json.loads(d)) for t, lt, d in v.messages
                        if t in ("/rig/samples", "/rig/result")]
        while len(live()) < len(raw) and time.monotonic() < deadline:
            try:
                v.handle(await asyncio.wait_for(v.ws.recv(), 0.2))
            except asyncio.TimeoutError:
                pass
        got = live()
        first_diff = None
        for i, ((t, m), (lt_topic, lt, g)) in enumerate(zip(raw, got)):
            if t != lt_topic or not same_frame(m, g):
                first_diff = {"index": i, "mcap": [t, str(m)[:200]], "live": [lt_topic, str(g)[:200]]}
                break
        times = [lt for _, lt, _ in got]
        own_time = all(lt == round(1e9 * (g["t0_s"] if t == "/rig/samples" else g["time_s"]))
                       for t, lt, g in got)
        events = [json.loads(d)["message"] for t, _, d in v.messages if t == "/event"]
        await v.ws.close()
        report = {"run_exit": code, "mcap_rig_frames": len(raw), "live_rig_frames": len(got),
                  "results": sum(1 for t, _ in raw if t == "/rig/result"),
                  "first_difference": first_diff,
                  "log_times_non_decreasing": all(x <= y for x, y in zip(times, times[1:])),
                  "log_time_is_frame_time": own_time, "events": events[:20],
                  "run_stderr": run.stderr_text(), "serve_stderr": serve.stderr_text()}
        print(json.dumps(report))
        ok = (code == 0 and first_diff is None and len(got) == len(raw) and raw
              and report["log_times_non_decreasing"] and own_time)
        return 0 if ok else 1
    finally:
        if run is not None:
            run.kill()
        serve.kill()


async def bench(a):
    """`--repeat` rounds of the `--viewer` modes, interleaved (so a change of the machine's load
    falls on every mode alike); prints each run, then the median hits/s of each mode."""
    modes = a.viewer.split(",")
    rates = {m: [] for m in modes}
    cpu = {m: [] for m in modes}
    worst = 0
    for _ in range(a.repeat):
        for m in modes:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            code, rate = await bench_one(a, m)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            # the run is the only child waited for in between: its CPU time, all threads
            cpu[m].append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
            worst = max(worst, code)
            if rate is not None:
                rates[m].append(rate)
    med = lambda d: {m: statistics.median(r) if r else None for m, r in d.items()}
    print(json.dumps({"median_hits_per_s": med(rates), "median_cpu_s": med(cpu),
                      "runs": a.repeat, "script": a.script}))
    return worst


async def bench_one(a, mode):
    if os.path.exists(a.out):
        os.remove(a.out)
    run = Run(run_argv(a, viewer=mode in ("reading", "stalled"), live=mode != "none"))
    try:
        return await bench_run(a, run, mode)
    except BaseException:
        print("swinglab's stderr:\n" + run.stderr_text(), file=sys.stderr)
        raise
    finally:
        run.kill()


async def bench_run(a, run, mode):
    stalled = mode == "stalled"
    v = reader = None
    if mode in ("reading", "stalled"):
        url = run.wait_err(r"live: serving (ws://\S+)").group(1)
        # A stalled viewer: the library stops reading the socket once one message is queued,
        # so the kernel's buffers fill and the server's queue for it backs up.
        v = await Viewer.open(url, max_queue=1 if stalled else None)
        await v.subscribe_all()
        reader = None if stalled else asyncio.ensure_future(v.read_until(10**12))
    while not any(l is not None and l.startswith("recorded ") for _, l in list(run.err)):
        if run.proc.poll() is not None:
            break
        await asyncio.sleep(0.05)
    mcap_hits = sum(1 for t, _, _ in read_mcap(a.out)[0] if t == "/hitter/hit")
    if reader is not None:
        reader.cancel()
        try:
            await reader
        except (asyncio.CancelledError, Exception):
            pass
    received = len(v.messages) if v else 0
    if stalled:
        v.ws.transport.abort()
    elif v:
        await v.ws.close()
    code = run.finish()
    hit_times = [t for t, l in run.out if l is not None and l.startswith("swing ")]
    rate = (len(hit_times) - 1) / (hit_times[-1] - hit_times[0]) if len(hit_times) > 1 else None
    stopped = [l for _, l in run.err if l is not None and l.startswith("live: stopped")]
    print(json.dumps({"viewer": mode, "run_exit": code, "hits_printed": len(hit_times),
                      "mcap_hits": mcap_hits, "hits_per_s": rate, "received": received,
                      "live": stopped[0] if stopped else None}))
    return (0 if code == 0 and mcap_hits == len(hit_times) else 1), rate


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["check", "bench", "rig"])
    p.add_argument("bin")
    p.add_argument("script")
    p.add_argument("out")
    p.add_argument("--state-topics", default="")
    p.add_argument("--rig-profile", default="bats/wood-rod", help="rig: the profile served")
    p.add_argument("--viewer", default="none,idle,stalled,reading",
                   help="bench: comma-separated modes among none, idle, stalled, reading")
    p.add_argument("--repeat", type=int, default=1, help="bench: rounds of the modes")
    a = p.parse_args()
    job = {"check": check, "bench": bench, "rig": rig_check}[a.mode]
    sys.exit(asyncio.run(job(a)))


if __name__ == "__main__":
    main()
