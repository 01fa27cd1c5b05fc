"""Atomic writes (defect 9 of issue 9): whole files, group-readable modes, links
kept, and nothing left behind by an exception, Ctrl-C or SIGTERM."""

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time

import pytest

from ctrkit.io.atomic import atomic_directory, atomic_write, atomic_write_bytes


def test_new_files_get_0666_minus_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        path = atomic_write_bytes(tmp_path / "m.bin", b"data")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644  # was 0600 (mkstemp's) before the fix
    assert path.read_bytes() == b"data"
    os.chmod(path, 0o640)
    atomic_write_bytes(path, b"new")
    assert stat.S_IMODE(path.stat().st_mode) == 0o640  # an existing file keeps its mode


def test_a_symbolic_link_is_followed_and_kept(tmp_path):
    real = tmp_path / "models" / "real.ctrkmodel"
    real.parent.mkdir()
    real.write_bytes(b"old")
    link = tmp_path / "current.ctrkmodel"
    link.symlink_to(real)
    atomic_write_bytes(link, b"new")
    assert link.is_symlink()  # before the fix the link was replaced by a file
    assert real.read_bytes() == b"new"
    assert sorted(p.name for p in real.parent.iterdir()) == ["real.ctrkmodel"]


def test_an_exception_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "f.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(path, "w") as f:
            f.write("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(path, "w") as f:
            f.write("half")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


_WRITER = textwrap.dedent("""
    import sys, time
    from ctrkit.io.atomic import atomic_write, atomic_directory
    if sys.argv[2] == "file":
        with atomic_write(sys.argv[1], "w") as f:
            f.write("half")
            f.flush()
            print("writing", flush=True)
            time.sleep(60)
    else:
        with atomic_directory(sys.argv[1]) as d:
            (d / "a.csv").write_text("new run")
            print("writing", flush=True)
            time.sleep(60)
            (d / "b.csv").write_text("new run")
""")


@pytest.mark.parametrize("kind", ["file", "directory"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_killed_writer_leaves_the_old_version_whole(tmp_path, kind, sig):
    target = tmp_path / "out"
    if kind == "file":
        target.write_text("old")
    else:
        target.mkdir()
        (target / "a.csv").write_text("old run")
        (target / "b.csv").write_text("old run")
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), kind], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "writing\n"
    proc.send_signal(sig)
    proc.wait(timeout=30)
    assert proc.returncode != 0
    if kind == "file":
        assert target.read_text() == "old"
    else:
        assert (target / "a.csv").read_text() == "old run" and (target / "b.csv").read_text() == "old run"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no .out.*.tmp left behind


def test_a_directory_is_swapped_in_whole(tmp_path):
    target = tmp_path / "report"
    with atomic_directory(target) as d:
        (d / "summary.json").write_text("{}")
        assert not target.exists()
    assert (target / "summary.json").read_text() == "{}"
    old = os.umask(0o022)
    try:
        with atomic_directory(target) as d:
            (d / "other.csv").write_text("x")
    finally:
        os.umask(old)
    assert sorted(p.name for p in target.iterdir()) == ["other.csv"]  # the old run's files are gone
    assert stat.S_IMODE(target.stat().st_mode) == 0o755
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


def test_what_a_killed_writer_left_is_removed_only_when_its_process_is_gone_and_old(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)  # that process has exited
    stale = tmp_path / f".m.bin.{dead_pid}.abc.tmp"
    young = tmp_path / f".report.{dead_pid}.def.tmp"
    alive = tmp_path / f".m.bin.{os.getppid()}.ghi.tmp"
    other = tmp_path / ".m.bin.notapid.tmp"
    for p in (stale, alive, other):
        p.write_text("half")
    young.mkdir()
    hour_ago = time.time() - 3600
    for p in (stale, alive, other):
        os.utime(p, (hour_ago, hour_ago))
    atomic_write_bytes(tmp_path / "m.bin", b"data")
    with atomic_directory(tmp_path / "report") as d:
        (d / "a").write_text("x")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert stale.name not in names  # its writer is gone and it is old: removed
    assert {young.name, alive.name, other.name, "m.bin", "report"} == set(names)
