"""``ctrkit design`` as a user runs it: on a real Dask cluster (a ``dask scheduler`` and
``dask worker`` processes on 127.0.0.1), with a worker killed mid-study, killed and
resumed, and refused input (docs/design-format.md)."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ctrkit
from study_helpers import STUDY, write_study

DASK = str(Path(sys.executable).parent / "dask")


def ctrkit_cmd(*args):
    return [sys.executable, "-m", "ctrkit.cli", *args]


def run(*args, timeout=300, env=None):
    return subprocess.run(ctrkit_cmd(*args), capture_output=True, text=True, timeout=timeout, env=env)


def rows(path: Path) -> list:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r["kind"]]


def wait_rows(path: Path, count: int, proc, timeout=240.0) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        n = len(rows(path))
        if n >= count:
            return n
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"{path} did not reach {count} rows")


class Cluster:
    """A dask scheduler and workers (no nanny: a killed worker stays dead) on 127.0.0.1."""

    def __init__(self, folder: Path, workers: int):
        self.file = folder / "scheduler.json"
        self.procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                        "--scheduler-file", str(self.file)], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)]
        end = time.monotonic() + 60
        while not self.file.exists() and time.monotonic() < end:
            time.sleep(0.1)
        time.sleep(0.2)
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = [subprocess.Popen([DASK, "worker", self.address, "--no-nanny", "--nthreads", "1",
                                          "--no-dashboard", "--name", f"w{k}", "--host", "127.0.0.1"],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                        for k in range(workers)]
        self.procs += self.workers
        from distributed import Client

        with Client(self.address, timeout=30) as c:
            c.wait_for_workers(workers, timeout=120)

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()


@pytest.fixture
def cluster2(tmp_path):
    c = Cluster(tmp_path, 2)
    yield c
    c.close()


def test_on_an_existing_cluster_end_to_end(tmp_path, cluster2):
    study = write_study(tmp_path)
    out = tmp_path / "out"
    env = dict(os.environ, CTRKIT_PROGRESS_SECONDS="0.01")
    r = run("design", str(study), "-o", str(out), "--scheduler", cluster2.address, "--budget", "16", "--seed", "1", "--json",
            env=env)
    assert r.returncode in (0, 1), r.stderr
    # stderr is not a terminal here: progress comes as lines (the bar is for terminals).
    progress = [line for line in r.stderr.splitlines() if line.startswith("ctrkit: design ")]
    assert progress and all(re.search(r": designs \d+/16.* +\d+ % \(\d+ s\)$", line) for line in progress), progress
    summary = json.loads(r.stdout)
    assert summary["workers"] == 2 and summary["scheduler"] == cluster2.address
    assert summary["designs_evaluated"] == 16 and summary["evaluated_this_run"] == 16
    assert summary["start"]["targets_reached"] == 6
    table = rows(out / "designs.csv")
    assert len(table) == 17 and len({t["key"] for t in table}) == 17
    assert len({t["worker"] for t in table if t["kind"] == "search"}) == 2  # both workers evaluated designs
    assert (out / "pareto.png").stat().st_size > 0 and (out / "pareto.pdf").stat().st_size > 0
    for key in ("designs_evaluated", "best", "start", "seconds", "workers"):
        assert key in summary
    if summary["best"] is not None:
        best = ctrkit.load_robot(out / "best.yaml")
        q = ",".join(str(v) for v in best.home())
        fk = run("fk", str(out / "best.yaml"), "--joints", q, "--json")
        assert fk.returncode == 0, fk.stderr
        assert json.loads(fk.stdout)["converged"]


def test_a_worker_killed_mid_study_loses_no_design(tmp_path, cluster2):
    study = write_study(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(ctrkit_cmd("design", str(study), "-o", str(out), "--scheduler", cluster2.address, "--budget",
                                       "40", "--seed", "3", "--json"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_rows(out / "designs.csv", 8, proc)
        victim = cluster2.workers[0]
        victim.send_signal(signal.SIGKILL)
        victim.wait()
        before = {t["key"] for t in rows(out / "designs.csv")}
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 1), stderr
    summary = json.loads(stdout)
    table = rows(out / "designs.csv")
    keys = [t["key"] for t in table]
    assert len(keys) == 41 and len(set(keys)) == 41  # start + budget, every design exactly once
    assert summary["designs_evaluated"] == 40
    assert before < set(keys)  # the study went on after the kill, on the other worker
    assert len(before) < 41


def test_killed_and_resumed_evaluates_no_design_twice(tmp_path):
    study = write_study(tmp_path)
    out = tmp_path / "out"
    args = ("design", str(study), "-o", str(out), "--workers", "1", "--budget", "24", "--seed", "5", "--json")
    proc = subprocess.Popen(ctrkit_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        wait_rows(out / "designs.csv", 7, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its local cluster's worker processes
        proc.communicate()
    done = {t["key"] for t in rows(out / "designs.csv")}
    assert "start" in done and len(done) < 25
    r = run(*args)
    assert r.returncode in (0, 1), r.stderr
    summary = json.loads(r.stdout)
    keys = [t["key"] for t in rows(out / "designs.csv")]
    assert len(keys) == 25 and len(set(keys)) == 25 and done < set(keys)
    assert summary["evaluated_this_run"] == 25 - len(done) and summary["designs_evaluated"] == 24
    # The same designs as a study never interrupted: the search was replayed.
    clean = run("design", str(study), "-o", str(tmp_path / "clean"), "--workers", "1", "--budget", "24", "--seed", "5",
                "--json")
    assert clean.returncode in (0, 1), clean.stderr
    assert {t["key"] for t in rows(tmp_path / "clean" / "designs.csv")} == set(keys)
    assert json.loads(clean.stdout)["best"] == summary["best"]


def test_refused_input_is_one_line_and_exit_2(tmp_path):
    bad = write_study(tmp_path, STUDY.replace("sizes: [a]", "sizes: [q]"), "bad.yaml")
    r = run("design", str(bad), "-o", str(tmp_path / "o1"), "--workers", "1")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert r.stderr.startswith(f"ctrkit: error: {bad}: tubes[0].sizes: 'q' is not in the catalogue")
    assert not (tmp_path / "o1").exists()
    study = write_study(tmp_path)
    r = run("design", str(study), "-o", str(tmp_path / "o2"), "--scheduler", "tcp://127.0.0.1:9", "--budget", "4")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("ctrkit: error: --scheduler tcp://127.0.0.1:9: no Dask scheduler answered")
    for args, message in ((("--budget", "0"), "--budget must be in"), (("--workers", "0"), "--workers must be in"),
                          (("--scheduler", "127.0.0.1:9"), "give an address such as tcp://HOST:PORT")):
        r = run("design", str(study), "-o", str(tmp_path / "o3"), *args)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1
    r = run("design", str(study), "-o", str(tmp_path / "o4"), "--workers", "1", "--scheduler", "tcp://127.0.0.1:9")
    assert r.returncode == 2 and "not allowed with argument" in r.stderr
