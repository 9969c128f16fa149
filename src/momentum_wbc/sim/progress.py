"""A small text progress bar on stderr (no dependency), callable as ``progress(fraction)``.

It matches the ``progress`` callback of :func:`~momentum_wbc.sim.scenarios.run_scenario`. The bar stays silent
for the first ``delay`` seconds, so short runs print nothing, and it draws only on a terminal unless forced.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """A one-line progress bar redrawn in place (carriage return).

    Args:
        label: text in front of the bar.
        stream: where to draw (default: ``sys.stderr`` at call time).
        enabled: True to always draw, False to never draw, None to draw only if ``stream`` is a terminal.
        delay: wall time before the first draw [s]; runs that finish sooner print nothing.
        width: bar width [characters].
        min_interval: minimum wall time between redraws [s].
    """

    def __init__(
        self,
        label: str = "",
        stream: TextIO | None = None,
        enabled: bool | None = None,
        delay: float = 2.0,
        width: int = 30,
        min_interval: float = 0.1,
    ):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty()) if callable(isatty) else False
        self.enabled = enabled
        self.delay = float(delay)
        self.width = int(width)
        self.min_interval = float(min_interval)
        self._t0 = time.monotonic()
        self._last_draw = -float("inf")
        self._drawn = False
        self.fraction = 0.0

    def __call__(self, fraction: float, note: str = "") -> None:
        """Record progress ``fraction`` in [0, 1] and redraw if due.

        Args:
            fraction: completed share of the work (clipped to [0, 1]).
            note: optional text after the percentage (e.g. ``"2/3 runs"``).
        """
        self.fraction = min(1.0, max(0.0, float(fraction)))
        if not self.enabled:
            return
        now = time.monotonic()
        elapsed = now - self._t0
        if elapsed < self.delay or (now - self._last_draw < self.min_interval and self.fraction < 1.0):
            return
        self._last_draw = now
        self._draw(elapsed, note)

    def _draw(self, elapsed: float, note: str) -> None:
        filled = int(round(self.fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        eta = ""
        if 0.0 < self.fraction < 1.0:
            eta = f" eta {elapsed * (1.0 - self.fraction) / self.fraction:5.0f} s"
        tail = f" {note}" if note else ""
        self.stream.write(f"\r{self.label} [{bar}] {100 * self.fraction:5.1f}%{eta}{tail}\x1b[K")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Draw the final state (if anything was drawn) and end the line."""
        if self._drawn:
            self._draw(time.monotonic() - self._t0, "")
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.fraction = 1.0
        self.close()

    def __repr__(self) -> str:
        return (
            f"ProgressBar(label={self.label!r}, enabled={self.enabled}, delay={self.delay}, "
            f"width={self.width}, min_interval={self.min_interval})"
        )


__all__ = ["ProgressBar"]
