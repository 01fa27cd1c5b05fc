"""Atomic writes: a reader sees the old file (or folder) or the new one, never a
mix, and an interrupted write leaves nothing behind.

* :func:`atomic_write` / :func:`atomic_write_bytes`: a temporary file in the
  target's folder, flushed and fsynced, then renamed over the target (and the
  folder fsynced). New files get mode 0666 minus the umask (0644 for the usual
  umask 022, so the group can read saved models); a file that exists keeps its
  mode. A target that is a symbolic link is followed: the link's target is
  replaced and the link stays.
* :func:`atomic_savefig`: a matplotlib figure saved the same way.
* :func:`atomic_directory`: a folder (a report) written under a temporary name
  and swapped in whole; the old folder stays whole until the swap.

On an exception, Ctrl-C (SIGINT) or SIGTERM during the write the temporary file
or folder is removed. SIGKILL cannot be caught: what it leaves is named
``.NAME.PID.*.tmp`` beside the target (PID the writer's process id), and the
next write of the same target removes it once that process is gone and the
leftover is older than ten minutes (a guard for writers in another PID namespace).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Iterator, Union

__all__ = ["atomic_directory", "atomic_savefig", "atomic_write", "atomic_write_bytes", "new_file_mode"]

PathLike = Union[str, os.PathLike]


def _umask() -> int:
    try:  # Linux: read it without changing it (os.umask would race other threads)
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The mode a new file gets from open(): 0o666 minus the process umask."""
    return 0o666 & ~_umask()


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises SystemExit (so cleanup runs) instead of
    killing the process outright. Only where Python lets us: the main thread, and
    when nobody else handles SIGTERM."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        previous = signal.getsignal(signal.SIGTERM)
    except (ValueError, OSError):
        yield
        return
    if previous not in (signal.SIG_DFL, None):
        yield
        return

    def terminate(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


_STALE_AGE_S = 600.0


def _tmp_prefix(target: Path) -> str:
    return f".{target.name}.{os.getpid()}."


def _remove_stale(folder: Path, target: Path) -> None:
    """Removes what killed writers of `target` left (``.NAME.PID.*.tmp`` of a PID
    that no longer runs, older than ten minutes). Never fails the write."""
    import time

    head = f".{target.name}."
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    now = time.time()
    for e in entries:
        if not (e.name.startswith(head) and e.name.endswith((".tmp", ".old"))):
            continue
        pid = e.name[len(head):].split(".", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
            continue  # that writer still runs
        except ProcessLookupError:
            pass
        except OSError:  # PermissionError: it runs, as another user
            continue
        try:
            if now - e.stat(follow_symlinks=False).st_mtime < _STALE_AGE_S:
                continue
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
            else:
                os.unlink(e.path)
        except OSError:
            pass


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _target(path: PathLike) -> Path:
    """Where the bytes go: through symbolic links to the file they name."""
    p = Path(path)
    return Path(os.path.realpath(p)) if p.is_symlink() else p


@contextlib.contextmanager
def atomic_write(path: PathLike, mode: str = "wb", **open_args) -> Iterator:
    """``with atomic_write(path) as f: f.write(...)``: the target appears whole when
    the block ends without an exception, and not at all (the old file stays) otherwise."""
    if "w" not in mode:
        raise ValueError(f"atomic_write writes a new file; mode {mode!r} has no 'w'")
    target = _target(path)
    folder = target.parent if str(target.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    try:
        file_mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        file_mode = new_file_mode()
    _remove_stale(folder, target)
    with _sigterm_raises():
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=".tmp", dir=folder)
        try:
            os.fchmod(fd, file_mode)
            with os.fdopen(fd, mode, **open_args) as f:
                yield f
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    _fsync_dir(folder)


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Writes `data` to `path` atomically; returns the path."""
    with atomic_write(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_savefig(fig, path: PathLike, **savefig_args) -> Path:
    """``fig.savefig(path, ...)`` through :func:`atomic_write` (the format from the
    file name's suffix, PNG without one); returns the path."""
    fmt = savefig_args.pop("format", None) or (Path(path).suffix[1:].lower() or "png")
    with atomic_write(path, "wb") as f:
        fig.savefig(f, format=fmt, **savefig_args)
    return Path(path)


def _exchange(a: Path, b: Path) -> bool:
    """Swaps two paths in one step (Linux renameat2 RENAME_EXCHANGE); False when
    the system cannot."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a))


@contextlib.contextmanager
def atomic_directory(path: PathLike) -> Iterator[Path]:
    """``with atomic_directory("demo-report") as d: write files into d``: the folder
    is replaced whole when the block ends without an exception; until then (and
    after a failure or a kill) the old folder is untouched."""
    target = _target(path)
    parent = target.parent if str(target.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(parent, target)
    with _sigterm_raises():
        tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(target), suffix=".tmp", dir=parent))
        try:
            os.chmod(tmp, 0o777 & ~_umask())  # as mkdir would (mkdtemp makes 0700)
            yield tmp
            if target.exists() and _exchange(tmp, target):
                shutil.rmtree(tmp)  # now the old folder
            else:
                if target.exists():  # no atomic exchange here: two renames, the old one kept until the end
                    old = Path(tempfile.mkdtemp(prefix=_tmp_prefix(target), suffix=".old", dir=parent))
                    os.replace(target, old / target.name)
                    os.replace(tmp, target)
                    shutil.rmtree(old)
                else:
                    os.replace(tmp, target)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    _fsync_dir(parent)
