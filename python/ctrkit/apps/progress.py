"""Progress of a long computation (a fit, a stability map) for the person waiting.

On a terminal: rich's bars, one per phase. Anywhere else (a log file, CI, a pipe,
a notebook's captured stderr): a plain line with the current phase every
``interval`` seconds (5; the environment variable CTRKIT_PROGRESS_SECONDS sets
another), from a thread of its own, so a phase that reports seldom (one slow
slice, the exact validation) still shows that the work goes on, and work done
within the first interval prints nothing. The computation calls
``report(phase, fraction)``.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Optional, TextIO

__all__ = ["ProgressReport"]


class ProgressReport:
    """``with ProgressReport("fit lab3") as report: fit_model(robot, options, report)``.

    ``stream``: where it goes (stderr); ``bar``: force the rich bar (True) or the lines
    (False), None: the bar exactly when ``stream`` is a terminal; ``enabled`` False: silent."""

    def __init__(self, label: str, stream: Optional[TextIO] = None, interval: Optional[float] = None,
                 bar: Optional[bool] = None, enabled: bool = True):
        from rich.console import Console

        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        if interval is None:
            try:
                interval = float(os.environ.get("CTRKIT_PROGRESS_SECONDS", "5"))
            except ValueError:
                interval = 5.0
        self.interval = interval if interval > 0 else 5.0
        self.enabled = enabled
        self._console = Console(file=self.stream, force_terminal=bar)
        self.bar = self._console.is_terminal if bar is None else bool(bar)
        self._lock = threading.Lock()
        self._phase: Optional[str] = None
        self._fraction = 0.0
        self._t0 = time.monotonic()
        self._printed = self._t0
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._progress = None
        self._tasks: dict = {}

    def __enter__(self) -> "ProgressReport":
        self._t0 = self._printed = time.monotonic()
        if not self.enabled:
            return self
        if self.bar:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                      TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(),
                                      console=self._console, transient=True)
            self._progress.__enter__()
        else:
            self._thread = threading.Thread(target=self._tick, name="ctrkit-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def __call__(self, phase: str, fraction: float) -> None:
        """Reports that ``phase`` is ``fraction`` (0..1) done."""
        if not self.enabled:
            return
        fraction = min(max(float(fraction), 0.0), 1.0)
        if self._progress is not None:
            if phase not in self._tasks:
                self._tasks[phase] = self._progress.add_task(phase, total=1.0)
            self._progress.update(self._tasks[phase], completed=fraction)
            return
        with self._lock:
            self._phase, self._fraction = phase, fraction

    def _line(self) -> None:
        with self._lock:
            if self._phase is None:
                return
            text = (f"ctrkit: {self.label}: {self._phase} {100 * self._fraction:3.0f} % "
                    f"({time.monotonic() - self._t0:.0f} s)")
            self._printed = time.monotonic()
        print(text, file=self.stream, flush=True)

    def _tick(self) -> None:
        while not self._stop.wait(min(self.interval, 0.5)):
            if time.monotonic() - self._printed >= self.interval:
                self._line()
