#!/usr/bin/env python3
"""Loopback HTTP server for the Zarr HTTP store tests: serves a folder with Range support
(bytes=a-b, bytes=a-, bytes=-N) and HTTP/1.1 keep-alive, with faults injected on demand.

Usage: zarr_http_server.py ROOT [--latency=SECONDS] [--tls=CERT.pem,KEY.pem]
(--latency: every file request waits this long before its reply, as a distant object store would;
for benchmarks of transfers in flight.)
Prints "PORT <n>" on its first line once listening on 127.0.0.1 (port chosen by the system).

Control endpoints (not files):
  GET  /__stats            -> {"requests": n, "files": n, "by_path": {path: n}, "faults": n}
  POST /__config  (JSON)   -> resets the counters and sets the fault:
       {"fault": "none" | "500" | "reset" | "slow" | "truncate" | "badlength" | "norange",
        "count": N,            # the first N matching requests are faulty (-1: all of them)
        "match": "substr",     # only paths containing this (default: every file)
        "delay": seconds}      # for "slow": wait before the first byte
  Faults: 500 = an HTTP 500 reply; reset = headers and half the body, then a TCP reset;
  slow = the first byte after `delay` seconds; truncate = Content-Length of the full body but
  only half of it sent, then the connection closed; badlength = for a range request, a 206 whose
  body is one byte short of its Content-Range (Content-Length matching the short body);
  norange = the Range header ignored (200 with the whole value).
"""
import json
import os
import socket
import struct
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

ROOT = os.path.realpath(sys.argv[1])
LATENCY = 0.0
TLS = None
for arg in sys.argv[2:]:
    if arg.startswith("--latency="):
        LATENCY = float(arg.split("=", 1)[1])
    elif arg.startswith("--tls="):
        TLS = arg.split("=", 1)[1].split(",")
LOCK = threading.Lock()
STATE = {"requests": 0, "files": 0, "faults": 0, "by_path": {}}
CONFIG = {"fault": "none", "count": 0, "match": "", "delay": 0.0}


def take_fault(path):
    """The fault for this request (and counts it), or None."""
    with LOCK:
        STATE["files"] += 1
        STATE["by_path"][path] = STATE["by_path"].get(path, 0) + 1
        if CONFIG["fault"] == "none" or CONFIG["match"] not in path:
            return None
        if CONFIG["count"] == 0:
            return None
        if CONFIG["count"] > 0:
            CONFIG["count"] -= 1
        STATE["faults"] += 1
        return CONFIG["fault"]


def parse_range(header, size):
    """(first, last) inclusive, or None when unsatisfiable. header like 'bytes=a-b'."""
    spec = header.strip()
    if not spec.startswith("bytes=") or "," in spec:
        return "ignore"
    a, _, b = spec[6:].partition("-")
    if a == "":
        n = int(b)
        if n == 0 or size == 0:
            return None
        return (max(0, size - n), size - 1)
    first = int(a)
    last = int(b) if b else size - 1
    if first >= size:
        return None
    return (first, min(last, size - 1))


class Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    disable_nagle_algorithm = True  # headers and body go out in separate writes

    def log_message(self, *args):
        pass

    def reply(self, code, body, headers=()):
        self.send_response(code)
        for k, v in headers:
            self.send_header(k, v)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def do_POST(self):
        n = int(self.headers.get("Content-Length", "0"))
        data = self.rfile.read(n)
        if self.path == "/__config":
            cfg = json.loads(data or b"{}")
            with LOCK:
                CONFIG.update({"fault": "none", "count": 0, "match": "", "delay": 0.0})
                CONFIG.update(cfg)
                STATE.update({"requests": 0, "files": 0, "faults": 0, "by_path": {}})
            self.reply(200, b"{}", [("Content-Type", "application/json")])
        else:
            self.reply(405, b"")

    def do_GET(self):
        with LOCK:
            STATE["requests"] += 1
        path = self.path.split("?", 1)[0]
        if path == "/__stats":
            with LOCK:
                body = json.dumps(STATE).encode()
            self.reply(200, body, [("Content-Type", "application/json")])
            return
        rel = path.lstrip("/")
        full = os.path.realpath(os.path.join(ROOT, rel))
        if not full.startswith(ROOT + os.sep) or not os.path.isfile(full):
            take_fault(rel)  # counts as a fetch
            self.reply(404, b"not found")
            return
        fault = take_fault(rel)
        if LATENCY > 0:
            time.sleep(LATENCY)
        with open(full, "rb") as f:
            data = f.read()
        if fault == "500":
            self.reply(500, b"injected failure")
            return
        if fault == "slow":
            time.sleep(float(CONFIG.get("delay", 2.0)))
        code, body, headers = 200, data, []
        rng = self.headers.get("Range")
        if rng and fault != "norange":
            r = parse_range(rng, len(data))
            if r is None:
                self.reply(416, b"", [("Content-Range", "bytes */%d" % len(data))])
                return
            if r != "ignore":
                first, last = r
                code, body = 206, data[first:last + 1]
                headers = [("Content-Range", "bytes %d-%d/%d" % (first, last, len(data)))]
                if fault == "badlength" and len(body) > 1:
                    body = body[:-1]
        if fault in ("reset", "truncate"):
            self.send_response(code)
            for k, v in headers:
                self.send_header(k, v)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body[: len(body) // 2])
            self.wfile.flush()
            if fault == "reset":
                self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            self.close_connection = True
            try:
                self.connection.shutdown(socket.SHUT_RDWR) if fault == "truncate" else None
            except OSError:
                pass
            self.connection.close()
            return
        self.reply(code, body, headers)


class Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True
    request_queue_size = 128  # 16 transfers connect at once


def main():
    server = Server(("127.0.0.1", 0), Handler)
    if TLS:
        import ssl
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        context.load_cert_chain(TLS[0], TLS[1])
        server.socket = context.wrap_socket(server.socket, server_side=True)
    print("PORT %d" % server.server_address[1], flush=True)
    # Exit when the parent closes our stdin (the test ended or crashed).
    def watch():
        sys.stdin.read()
        os._exit(0)
    threading.Thread(target=watch, daemon=True).start()
    server.serve_forever()


if __name__ == "__main__":
    main()
