#!/usr/bin/python3
"""A bounded soak of `wmfc serve` on loopback (docs/reliability.md, section 4).

Starts `wmfc serve` on a free loopback port (on the micro data set's detector, built here with
the commands the crash test uses, unless --bands names one), then for --duration seconds CLIENTS
threads send a seeded mix of valid and invalid requests:

  valid       2-8 PNG frames                              -> 200, or 503 when the queue is full
  oversized   a body above --max-body-mb                  -> 413
  frames      more frames than --max-frames               -> 413 (or 503)
  malformed   a multipart body cut off inside a part      -> 400
  wrong_image a part that is not an image                 -> 400 (or 503)
  mixed_size  two frames of different sizes               -> 400 (or 503)
  slow        headers, then the body a byte per 0.25 s    -> 408 at --request-timeout

Any other answer, a connection error, or no answer is an unexpected error. At the end the server
gets SIGTERM and must exit 0. Reports requests served, answers by kind (expected / unexpected),
p50/p99 latency of the valid requests and the server's resident memory (VmRSS) after the warm-up
and at the end. Exit 1 when an unexpected error occurred, the memory grew by --max-growth or more,
or the server did not stop cleanly.

  /usr/bin/python3 scripts/serve_soak.py --duration 600 [--json soak.json]

Python standard library only.
"""
import argparse
import json
import os
import random
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BOUNDARY = "wmfcSoakBoundary"

# kind -> the statuses that are the right answer. /classify admits a request (or answers 503)
# before it decodes the frames; bodies that cpp-httplib refuses (size, multipart, time) never
# reach that point.
EXPECTED = {
    "valid": {200, 503},
    "oversized": {413},
    "frames": {413, 503},
    "malformed": {400},
    "wrong_image": {400, 503},
    "mixed_size": {400, 503},
    "slow": {408},
}
WEIGHTS = {"valid": 50, "oversized": 8, "frames": 8, "malformed": 10, "wrong_image": 10,
           "mixed_size": 10, "slow": 4}


def png(width, height, bar_x):
    """An RGB PNG: a gray frame with a dark vertical bar at bar_x."""
    rows = []
    for _ in range(height):
        row = bytearray(b"\x80\x80\x80" * width)
        for x in range(max(0, bar_x - 4), min(width, bar_x + 4)):
            row[3 * x:3 * x + 3] = b"\x20\x20\x20"
        rows.append(b"\x00" + bytes(row))

    def chunk(tag, data):
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))


def multipart(parts):
    body = b""
    for i, content in enumerate(parts):
        body += (f"--{BOUNDARY}\r\nContent-Disposition: form-data; name=\"frame\"; "
                 f"filename=\"f{i}.png\"\r\nContent-Type: image/png\r\n\r\n").encode() + content + b"\r\n"
    return body + f"--{BOUNDARY}--\r\n".encode()


def request_bytes(body, length=None):
    head = (f"POST /classify?fps=10 HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
            f"Content-Type: multipart/form-data; boundary={BOUNDARY}\r\n"
            f"Content-Length: {len(body) if length is None else length}\r\n\r\n").encode()
    return head, body


def exchange(port, head, body, pace=None, timeout=30.0):
    """Sends a request and reads the answer until the server closes. Returns (status, body) or
    raises OSError. `pace`: seconds between single body bytes (a slow client). The body is sent
    while watching for an early answer (a 413 comes before the body is read)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(head)
        sent = 0
        answer = b""
        deadline = time.monotonic() + timeout
        while sent < len(body):
            readable, _, _ = select.select([s], [], [], pace or 0)
            if readable:
                break  # the server answered before the body was complete
            step = 1 if pace else 65536
            try:
                sent += s.send(body[sent:sent + step])
            except (BrokenPipeError, ConnectionResetError):
                break
            if time.monotonic() > deadline:
                raise OSError("no answer within %.0f s" % timeout)
        while True:
            readable, _, _ = select.select([s], [], [], max(0.0, deadline - time.monotonic()))
            if not readable:
                raise OSError("no answer within %.0f s" % timeout)
            try:
                data = s.recv(65536)
            except ConnectionResetError:
                if answer:
                    break
                raise
            if not data:
                break
            answer += data
    if not answer.startswith(b"HTTP/1.1 "):
        raise OSError("not an HTTP answer: %r" % answer[:60])
    status = int(answer[9:12])
    return status, answer.split(b"\r\n\r\n", 1)[-1]


class Soak:
    def __init__(self, args, port):
        self.args = args
        self.port = port
        self.frames = [png(128, 64, 8 + 12 * i) for i in range(8)]
        self.small = png(64, 32, 10)
        self.lock = threading.Lock()
        self.answers = {}  # (kind, status or error text) -> count
        self.unexpected = []  # first examples
        self.latency = []  # seconds of valid requests answered 200
        self.stop_at = 0.0

    def make(self, kind, rng):
        a = self.args
        if kind == "valid":
            return request_bytes(multipart(self.frames[:rng.randint(2, 8)])), None
        if kind == "oversized":
            return request_bytes(os.urandom(int(a.max_body_mb * (1 << 20)) + 1024)), None
        if kind == "frames":
            return request_bytes(multipart([self.frames[i % 8] for i in range(a.max_frames + 1)])), None
        if kind == "malformed":
            body = multipart(self.frames[:3])
            return request_bytes(body[:len(body) // 2]), None
        if kind == "wrong_image":
            return request_bytes(multipart([self.frames[0], b"this is not an image\n"])), None
        if kind == "mixed_size":
            return request_bytes(multipart([self.frames[0], self.small])), None
        return request_bytes(multipart(self.frames[:2])), 0.25  # slow

    def client(self, index):
        rng = random.Random(self.args.seed * 100 + index)
        kinds = list(WEIGHTS)
        weights = [WEIGHTS[k] for k in kinds]
        while time.monotonic() < self.stop_at:
            kind = rng.choices(kinds, weights)[0]
            (head, body), pace = self.make(kind, rng)
            start = time.monotonic()
            try:
                status, answer = exchange(self.port, head, body, pace)
                outcome = status
                ok = status in EXPECTED[kind]
                if ok and status >= 400:
                    ok = json.loads(answer).get("status") == status
            except (OSError, ValueError) as e:
                outcome, ok, answer = type(e).__name__, False, str(e).encode()
            took = time.monotonic() - start
            with self.lock:
                key = (kind, outcome)
                self.answers[key] = self.answers.get(key, 0) + 1
                if kind == "valid" and outcome == 200:
                    self.latency.append(took)
                if not ok and len(self.unexpected) < 10:
                    self.unexpected.append(f"{kind}: {outcome}: {answer[:200]!r}")

    def run(self):
        self.stop_at = time.monotonic() + self.args.duration
        threads = [threading.Thread(target=self.client, args=(i,)) for i in range(self.args.clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def percentile(values, q):
    values = sorted(values)
    if not values:
        return float("nan")
    k = min(len(values) - 1, max(0, int(round(q * (len(values) - 1)))))
    return values[k]


def build_detector(wmfc, work, threads):
    """The micro data set and a tiny detector, as scripts/crash_test.sh makes them."""
    ex = os.path.join(ROOT, "experiments")
    base = [wmfc, "--quiet", "--threads", str(threads)]
    sets = ["--set", f"data.manifest={work}/data/manifest.yaml", "--set", f"cache.dir={work}/cache",
            "--set", f"tokenizer.checkpoint={work}/tok/tokenizer.pt",
            "--set", "tokenizer.native.widths=[16,24,32]", "--set", "data.trim_frames=0",
            "--set", "data.resolution=[128,64]"]
    steps = [
        ["synth", "--config", f"{ex}/synth.yaml", "--scale", "micro", "--out", f"{work}/data"],
        ["tokenizer", "train", "-c", f"{ex}/tokenizer.yaml", *sets, "--set", "train.epochs=1",
         "--set", f"train.out={work}/tok"],
        ["encode", "-c", f"{ex}/common.yaml", *sets],
        ["train", "-c", f"{ex}/success.yaml", *sets, "--set", "train.epochs=1",
         "--set", f"train.out={work}/success"],
        ["train", "-c", f"{ex}/failure.yaml", *sets, "--set", "train.epochs=1",
         "--set", f"train.out={work}/failure"],
        ["calibrate", "-c", f"{ex}/paper.yaml", *sets, "--set", f"calibration.success_run={work}/success",
         "--set", f"calibration.failure_run={work}/failure",
         "--set", f"calibration.bands={work}/bands/bands.json"],
    ]
    for step in steps:
        subprocess.run(base + step, check=True, stdout=subprocess.DEVNULL)
    return f"{work}/bands/bands.json"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--wmfc", default=os.environ.get("WMFC_BINARY", os.path.join(ROOT, "build", "wmfc")))
    p.add_argument("--bands", help="bands.json of a calibrated detector (default: build the micro one)")
    p.add_argument("--work", help="work folder (default: a fresh temporary folder)")
    p.add_argument("--duration", type=float, default=600, help="seconds of load (default 600)")
    p.add_argument("--clients", type=int, default=4, help="concurrent clients (default 4)")
    p.add_argument("--threads", type=int, default=1, help="wmfc --threads (default 1)")
    p.add_argument("--workers", type=int, default=1, help="serve --workers (default 1)")
    p.add_argument("--queue", type=int, default=2, help="serve --queue (default 2)")
    p.add_argument("--max-body-mb", type=float, default=1, help="serve --max-body-mb (default 1)")
    p.add_argument("--max-frames", type=int, default=50, help="serve --max-frames (default 50)")
    p.add_argument("--request-timeout", type=float, default=2, help="serve --request-timeout (default 2)")
    p.add_argument("--warmup", type=int, default=20, help="valid requests before the first RSS (default 20)")
    p.add_argument("--max-growth", type=float, default=0.05, help="largest RSS growth allowed (default 0.05)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", help="write the report here too")
    args = p.parse_args()

    work = args.work or tempfile.mkdtemp(prefix="wmfc-soak-")
    os.makedirs(work, exist_ok=True)
    t0 = time.monotonic()
    bands = args.bands or build_detector(args.wmfc, work, args.threads)
    print(f"[soak] detector {bands} ({time.monotonic() - t0:.1f} s)", file=sys.stderr)

    err = open(os.path.join(work, "serve.err"), "w")
    server = subprocess.Popen(
        [args.wmfc, "--threads", str(args.threads), "serve", "--bands", bands, "--port", "0",
         "--workers", str(args.workers), "--queue", str(args.queue), "--max-body-mb", str(args.max_body_mb),
         "--max-frames", str(args.max_frames), "--read-timeout", "1",
         "--request-timeout", str(args.request_timeout)],
        stdout=subprocess.PIPE, stderr=err, text=True)
    failures = []
    try:
        port = json.loads(server.stdout.readline())["port"]
        soak = Soak(args, port)
        rss_listening = rss_kib(server.pid)
        for _ in range(args.warmup):
            status, _ = exchange(port, *request_bytes(multipart(soak.frames[:8])))
            if status != 200:
                failures.append(f"warm-up request answered {status}")
        rss_start = rss_kib(server.pid)
        t_load = time.monotonic()
        soak.run()
        load_s = time.monotonic() - t_load
        rss_end = rss_kib(server.pid)
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.sendall(b"GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
            metrics = b""
            while chunk := s.recv(65536):
                metrics += chunk
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            code = server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            code = "did not stop within 30 s"
        err.close()

    total = sum(soak.answers.values())
    unexpected = sum(n for (kind, outcome), n in soak.answers.items() if outcome not in EXPECTED[kind])
    served = sum(n for (kind, outcome), n in soak.answers.items() if kind == "valid" and outcome == 200)
    growth = (rss_end - rss_start) / rss_start
    report = {
        "duration_s": round(load_s, 1), "clients": args.clients, "requests": total,
        "requests_per_s": round(total / load_s, 2), "served_200": served,
        "answers": {f"{k}:{o}": n for (k, o), n in sorted(soak.answers.items(), key=str)},
        "unexpected": unexpected, "unexpected_examples": soak.unexpected,
        "valid_latency_p50_ms": round(1000 * percentile(soak.latency, 0.5), 1),
        "valid_latency_p99_ms": round(1000 * percentile(soak.latency, 0.99), 1),
        "rss_listening_mib": round(rss_listening / 1024, 1), "rss_start_mib": round(rss_start / 1024, 1),
        "rss_end_mib": round(rss_end / 1024, 1), "rss_growth": round(growth, 4),
        "server_exit": code,
        "metrics_errors_total": next((line.split()[1] for line in metrics.decode().splitlines()
                                      if line.startswith("wmfc_http_errors_total")), None),
    }
    if unexpected:
        failures.append(f"{unexpected} unexpected answers")
    if growth >= args.max_growth:
        failures.append(f"resident memory grew {100 * growth:.1f} % (limit {100 * args.max_growth:.0f} %)")
    if code != 0:
        failures.append(f"server exit {code}")
    report["failures"] = failures
    text = json.dumps(report, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    if failures:
        print(f"serve_soak: FAILED: {'; '.join(failures)} (work folder {work})", file=sys.stderr)
        return 1
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    print("serve_soak: ok", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
