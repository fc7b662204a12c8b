"""A one-line progress bar on the terminal for long campaigns (silent when not a TTY)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    def __init__(
        self, total: int, label: str, *, stream: TextIO | None = None, enabled: bool | None = None
    ) -> None:
        self.total = max(total, 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.done = 0
        self.counts: dict[str, int] = {}
        self._start = time.monotonic()
        self._last = 0.0

    def update(self, status: str, n: int = 1) -> None:
        self.done += n
        self.counts[status] = self.counts.get(status, 0) + n
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.2 or self.done >= self.total):
            self._last = now
            self.stream.write("\r" + self.line(now))
            self.stream.flush()

    def line(self, now: float | None = None) -> str:
        elapsed = (now or time.monotonic()) - self._start
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        eta_text = f"ETA {eta:4.0f} s" if frac < 1 and eta == eta else f"{elapsed:4.0f} s"
        return f"{self.label} [{bar}] {self.done}/{self.total} ({counts}) {eta_text}"

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
