#!/usr/bin/env python3
"""A stand-in model server for timing model-bound evaluations, on loopback.

It answers every OpenAI chat-completions request after a fixed delay with one fixed reply
(a map point, a target and marker scores, which all three of TopV-Nav's questions accept),
many requests at once, and prints how many it answered when stopped. It is not a model: it
measures how well `topvnav eval --concurrency N` keeps a slow server busy.

    python3 bench/model_server.py --port 8765 --delay 0.5 &
    topvnav eval --split val --limit 64 --reasoner openai \
        --base-url http://127.0.0.1:8765/v1 --cache off --concurrency 64 --out out/bound
    python3 bench/model_server.py --bound out/bound --delay 0.5 --concurrency 64

The last form reads the run's records and prints the issue's bound: 1.25 × the largest of
the CPU-bound time (summed `seconds_sim` + `seconds_agent` over the cores), the server-bound
time (calls × delay ÷ concurrency) and the longest episode.
"""

import argparse
import json
import os
import signal
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

SCORES = ", ".join(f'"{i}": {0.9 if i == 1 else 0.5}' for i in range(1, 41))
CONTENT = (
    "The layout suggests a bedroom to the east. "
    '{"center": [25.0, 25.0], "target": [27.0, 25.5], "scores": {' + SCORES + "}}"
)


def reply_body() -> bytes:
    return json.dumps(
        {
            "id": "stand-in",
            "object": "chat.completion",
            "model": "stand-in",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": CONTENT}, "finish_reason": "stop"}],
        }
    ).encode()


def serve(port: int, delay: float) -> None:
    answered = [0]
    lock = threading.Lock()
    body = reply_body()

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def do_POST(self):  # noqa: N802 (http.server's name)
            length = int(self.headers.get("Content-Length", "0"))
            self.rfile.read(length)
            time.sleep(delay)
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            with lock:
                answered[0] += 1

        def log_message(self, *args):
            pass

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    server.daemon_threads = True
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        print(f"answered {answered[0]} requests", file=sys.stderr)


def bound(run: str, delay: float, concurrency: int, cores: int) -> None:
    records = [json.loads(line) for line in open(os.path.join(run, "episodes.jsonl"))]
    calls = sum(r["reasoner_calls"] for r in records)
    cpu = sum(r["seconds_sim"] + r["seconds_agent"] for r in records) / cores
    server = calls * delay / concurrency
    longest = max(r["seconds_sim"] + r["seconds_agent"] + r["seconds_model"] for r in records)
    floor = max(cpu, server, longest)
    print(
        f"{len(records)} episodes, {calls} calls: CPU-bound {cpu:.1f} s, server-bound {server:.1f} s, "
        f"longest episode {longest:.1f} s; the bound is 1.25 × {floor:.1f} = {1.25 * floor:.1f} s"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--delay", type=float, default=0.5, help="seconds before each answer")
    p.add_argument("--bound", metavar="RUN_DIR", help="print the time bound of a finished run instead of serving")
    p.add_argument("--concurrency", type=int, default=64, help="the run's --concurrency (with --bound)")
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="the machine's cores (with --bound)")
    a = p.parse_args()
    if a.bound:
        bound(a.bound, a.delay, a.concurrency, a.cores)
    else:
        serve(a.port, a.delay)


if __name__ == "__main__":
    main()
