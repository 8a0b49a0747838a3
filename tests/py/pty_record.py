"""Runs the console in a pseudo-terminal in a fresh working directory (default recording target
`logs/`), types the given `:` command lines, then quits with `q`. Prints one JSON object: the
exit code, the files in `logs/`, and what the console printed after leaving the terminal.

usage: pty_record.py EXE CWD PROFILES_DIR [COMMAND_LINE ...]
"""
import fcntl
import json
import os
import select
import struct
import subprocess
import sys
import termios
import time

exe, cwd, profiles = sys.argv[1:4]
lines = sys.argv[4:]
master, slave = os.openpty()
fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 140, 0, 0))
env = dict(os.environ, SWINGLAB_PROFILE="bats/wood-rod", SWINGLAB_PROFILES=profiles,
           TERM="xterm-256color")
env.pop("SWINGLAB_RECORD", None)


def make_controlling():
    os.setsid()
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


p = subprocess.Popen([exe], stdin=slave, stdout=slave, stderr=slave, env=env, cwd=cwd,
                     preexec_fn=make_controlling, close_fds=True)
out = b""


def settle(quiet=0.5, timeout=30.0):
    """Reads until the terminal has been quiet for `quiet` seconds."""
    global out
    end = time.time() + timeout
    last = time.time()
    while time.time() < end and time.time() - last < quiet:
        r, _, _ = select.select([master], [], [], 0.05)
        if r:
            try:
                out += os.read(master, 65536)
            except OSError:
                return
            last = time.time()


settle(quiet=1.0)
for line in lines:
    os.write(master, b":")
    settle(quiet=0.2)
    os.write(master, line.encode() + b"\r")
    settle(quiet=1.0)
os.write(master, b"q")
try:
    code = p.wait(timeout=30)
except subprocess.TimeoutExpired:
    p.kill()
    code = "timeout"
settle(quiet=0.3, timeout=2.0)
leave = out.rfind(b"\x1b[?1049l")
logs = os.path.join(cwd, "logs")
print(json.dumps({
    "code": code,
    "logs": sorted(os.listdir(logs)) if os.path.isdir(logs) else [],
    "after": out[leave:].decode("utf-8", "replace") if leave >= 0 else "",
}))
