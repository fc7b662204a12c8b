"""Progress of a long campaign on stderr: a one-line bar on a terminal, plain log lines at a
steady pace otherwise (CI logs, ``2>file``): every ``log_every`` seconds or every 5 % of the
phase, whichever comes first, with done/total, failures so far, rate and ETA."""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

__all__ = ["Progress"]


def _eta(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "?"
    if seconds >= 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 60:.1f} min" if seconds >= 120 else f"{seconds:.0f} s"


class Progress:
    """``enabled``: None picks the bar on a terminal and log lines elsewhere; True forces the
    bar, False is silent. ``log`` forces log lines (whatever the stream)."""

    def __init__(
        self,
        total: int,
        label: str,
        *,
        stream: TextIO | None = None,
        enabled: bool | None = None,
        log: bool | None = None,
        log_every: float = 10.0,
    ) -> None:
        self.total = max(total, 1)
        self.label = label
        self.stream = stream or sys.stderr
        tty = _isatty(self.stream)
        self.log = (enabled is None and not tty) if log is None else log
        self.enabled = self.log or (tty if enabled is None else enabled)
        self.log_every = log_every
        self.done = 0
        self.counts: dict[str, int] = {}
        self._start = time.monotonic()
        self._last = 0.0
        self._last_step = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        if self.enabled and self.log:
            self._write(f"{self.label}: started, {total} to evaluate\n")
            # a line every log_every seconds even while a long scenario or search runs
            self._ticker = threading.Thread(target=self._tick, daemon=True)
            self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(self.log_every):
            with self._lock:
                now = time.monotonic()
                if now - (self._last or self._start) >= self.log_every:
                    self._last = now
                    self._write(self.log_line(now) + "\n")

    def update(self, status: str, n: int = 1) -> None:
        self.done += n
        self.counts[status] = self.counts.get(status, 0) + n
        if not self.enabled:
            return
        with self._lock:
            self._show(time.monotonic())

    def set_counts(self, counts: dict[str, int]) -> None:
        """Replace the counts (and done, their sum) by ones read elsewhere: a search's
        episodes as its workers store them."""
        with self._lock:
            self.counts = dict(counts)
            self.done = sum(counts.values())
            if self.enabled:
                self._show(time.monotonic())

    def _show(self, now: float) -> None:
        if self.log:
            step = int(20 * min(self.done / self.total, 1.0))  # 5 % steps
            due = now - (self._last or self._start) >= self.log_every
            if due or step > self._last_step or self.done >= self.total:
                self._last, self._last_step = now, step
                self._write(self.log_line(now) + "\n")
        elif now - self._last > 0.2 or self.done >= self.total:
            self._last = now
            self._write("\r" + self.line(now))

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()

    def _rates(self, now: float | None) -> tuple[float, float, float]:
        elapsed = (now or time.monotonic()) - self._start
        frac = min(self.done / self.total, 1.0)
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        return elapsed, frac, eta

    def _counts(self) -> str:
        return ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))

    def line(self, now: float | None = None) -> str:
        elapsed, frac, eta = self._rates(now)
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        eta_text = f"ETA {eta:4.0f} s" if frac < 1 and eta == eta else f"{elapsed:4.0f} s"
        return f"{self.label} [{bar}] {self.done}/{self.total} ({self._counts()}) {eta_text}"

    def log_line(self, now: float | None = None) -> str:
        elapsed, frac, eta = self._rates(now)
        rate = self.done / elapsed * 60 if elapsed > 0 else float("nan")
        failures = self.counts.get("failed", 0)
        errors = self.counts.get("error", 0)
        tail = f"ETA {_eta(eta)}" if frac < 1 else f"done in {_eta(elapsed)}"
        return (
            f"{self.label}: {self.done}/{self.total} ({frac:.0%}), {failures} failing, "
            f"{errors} errors so far; {rate:.1f}/min, {tail}"
        )

    def close(self) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
        if self.enabled and not self.log:
            self._write("\n")


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
