"""Progress of long work on stderr: the quantity that matters, percent and time left.

One small reporter for every long job (SPH runs, indentation, sweeps, calibration):

    with Progress(total=4000.0, unit="N", label="FC ramp", quiet=args.quiet) as bar:
        ...
        bar.update(force_n, note="3.2 mm")

It draws one line, rewritten in place (``\\r``), at most `min_interval_s` apart:
``FC ramp  2134.0 / 4000.0 N   53%  1m12s left  3.2 mm``. It is silent with
`quiet=True` or when stderr is not a terminal (pipes, CI, tests), unless `force=True`
(which also writes plain lines instead of rewriting, for log files). The time left
is estimated from the rate since the start (elapsed * (total - done) / done), the
estimate a person can check against the clock.
"""
from __future__ import annotations

import sys
import time


def format_duration(seconds: float) -> str:
    """`3h05m`, `1m12s`, `8s`; `?` for an unknown (non-finite or negative) duration."""
    if not (seconds >= 0.0) or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{(s % 3600) // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class Progress:
    """Progress line on stderr (see the module docstring). `total` > 0 in `unit`."""

    def __init__(self, total: float, unit: str = "", label: str = "", *, quiet: bool = False,
                 force: bool = False, stream=None, min_interval_s: float = 0.5,
                 clock=time.monotonic):
        if not (total > 0.0):
            raise ValueError(f"progress total must be > 0, got {total!r}")
        self.total = float(total)
        self.unit = unit
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = (not quiet) and (tty or force)
        self.rewrite = tty and not force
        self.min_interval_s = float(min_interval_s)
        self._clock = clock
        self._t0 = clock()
        self._last = -float("inf")
        self.done = 0.0
        self._width = 0

    def fraction(self) -> float:
        return min(max(self.done / self.total, 0.0), 1.0)

    def eta_s(self) -> float:
        """Seconds left at the mean rate so far (inf before any progress)."""
        f = self.fraction()
        if f <= 0.0:
            return float("inf")
        return (self._clock() - self._t0) * (1.0 - f) / f

    def line(self, note: str = "") -> str:
        left = "done" if self.fraction() >= 1.0 else f"{format_duration(self.eta_s())} left"
        parts = [self.label, f"{self.done:.1f} / {self.total:.1f} {self.unit}".rstrip(),
                 f"{100.0 * self.fraction():3.0f}%", left, note]
        return "  ".join(p for p in parts if p)

    def update(self, done: float, note: str = "", *, final: bool = False) -> None:
        """Set the quantity done so far (same unit as total); draws if due."""
        self.done = float(done)
        if not self.enabled:
            return
        now = self._clock()
        if not final and now - self._last < self.min_interval_s:
            return
        self._last = now
        text = self.line(note)
        if self.rewrite:
            pad = max(self._width - len(text), 0)
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self, note: str = "") -> None:
        """Draw the last state and end the line."""
        if self.enabled:
            self.update(self.done, note, final=True)
            if self.rewrite:
                self.stream.write("\n")
                self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
