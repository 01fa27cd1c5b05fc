"""Memory of ``ctrkit teleop --record`` over time (issue 9 defect 8: it grew
0.66 MB/s in memory), then SIGTERM: is the recording complete?

    python benchmarks/bench_record.py ROBOT|MODEL [--seconds 120]
"""

import argparse
import csv
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def rss_mb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--seconds", type=float, default=120.0)
    a = ap.parse_args()
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    out = Path(tempfile.mkdtemp()) / "rec"
    proc = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "teleop", a.model, "--port", str(port),
                             "--record", str(out)], stdout=subprocess.PIPE, text=True)
    while "ctrkit teleop: open" not in proc.stdout.readline():  # after viser's banner
        pass
    start = time.time()
    samples = []
    while time.time() - start < a.seconds:
        time.sleep(min(10.0, a.seconds / 12))
        size = sum(f.stat().st_size for f in out.iterdir()) / 2**20
        samples.append((time.time() - start, rss_mb(proc.pid), size))
        print(f"t {samples[-1][0]:6.1f} s  RSS {samples[-1][1]:7.1f} MB  files {samples[-1][2]:6.1f} MB", flush=True)
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=60)
    with (out / "telemetry.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    whole = all(len(r) == len(rows[0]) for r in rows)
    (t0, m0, _), (t1, m1, _) = samples[len(samples) // 4], samples[-1]
    print(f"RSS growth {(m1 - m0) / (t1 - t0) * 1e3:.1f} kB/s from {t0:.0f} s to {t1:.0f} s (files grow "
          f"{(samples[-1][2] - samples[0][2]) / (samples[-1][0] - samples[0][0]):.2f} MB/s); after SIGTERM: exit "
          f"{code}, telemetry.csv {len(rows) - 1} rows, every row whole: {whole}, last time "
          f"{float(rows[-1][0]):.3f} s")


if __name__ == "__main__":
    main()
