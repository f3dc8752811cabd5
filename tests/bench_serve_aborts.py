"""How long a one-line append takes after each of 20 aborts in a `serve` session with 2 000
queued moves (half as CALLs of a PROC, half as plain MOVLs), and whether a subscriber's
stream goes on. Not a test (wall time): ``python tests/bench_serve_aborts.py``."""

import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from test_serve import ask, receive, server  # noqa: E402
from websockets.sync.client import connect  # noqa: E402


def moves(n: int, k0: int = 0) -> str:
    return "\n".join(f"MOVL ({300 + 20 * math.sin(k / 7):.3f}, {20 * math.cos(k / 5):.3f}, 50, 0)"
                     for k in range(k0, k0 + n))


def main(aborts: int = 20) -> float:
    body = moves(10).replace("MOVL", "  MOVL")
    with server() as url, connect(url, max_size=None) as ws:
        ask(ws, "hello")
        ask(ws, "subscribe")
        assert ask(ws, "append", text=f"PROC p()\n{body}\nENDPROC")["ok"]
        worst, last_t = 0.0, -1.0
        for a in range(aborts):
            r = ask(ws, "append", text="\n".join(["CALL p()"] * 100) + "\n" + moves(1000, a))
            assert r["ok"], r
            for _ in range(3):
                rows = receive(ws)["rows"]
                assert rows[0][0] > last_t, "the stream went back in time"
                last_t = rows[-1][0]
            assert ask(ws, "abort")["ok"]
            for text in ("SPEED 100", "HAND lefty", "MOVL (310, 5, 50, 0)"):
                began = time.perf_counter()
                r = ask(ws, "append", text=text)
                took = time.perf_counter() - began
                assert r["ok"], r
                worst = max(worst, took)
            print(f"abort {a + 1}: slowest one-line append so far {worst * 1e3:.1f} ms", flush=True)
        return worst


if __name__ == "__main__":
    print(f"worst {main() * 1e3:.1f} ms")
