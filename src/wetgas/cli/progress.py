"""Progress of the long commands on stderr, by wall time, never on stdout.

The layers below report between chunks of work (a few per second at most: a Python call
each, nothing in the numba loops); :class:`ProgressLine` decides by the wall clock what
is shown.  On a terminal one line is redrawn in place (at most every
``min_interval`` s); elsewhere (a pipe, a log file) a plain line is written once
:data:`FIRST_S` seconds of work have passed and then every :data:`EVERY_S` seconds, so a
run of under a second stays silent and a long one in a log shows it is alive.  The last
update of a run (phase 'done') is always written once anything was.

An update is a dict: ``phase`` (str), ``done`` and ``total`` (counts of the phase, the
same numbers the command reports at the end) or else ``collisions``, ``fraction`` (of the
whole run, for the bar and the ETA; default ``done / total``), and optionally
``temperature``, ``wall_s`` and ``eta_s`` (else measured from this object's clock).
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["ProgressLine", "FIRST_S", "EVERY_S"]

#: Off a terminal: seconds of work before the first line, and between lines.
FIRST_S = 1.0
EVERY_S = 5.0
#: The clock, monotonic seconds (a seam for tests).
now = time.monotonic

_PHASES = {"warmup": "warm-up"}


def clock_text(seconds) -> str:
    """``MM:SS`` or ``H:MM:SS``; ``--:--`` for None or a non-finite value."""
    if seconds is None or not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class ProgressLine:
    """A progress line with ETA on a stream, throttled by wall time (module docstring).

    Parameters
    ----------
    stream : file object
        Where to write (default ``sys.stderr``).
    enabled : bool
        Write at all (default True).
    width : int
        Characters of the bar.
    min_interval : float, optional
        Seconds between updates: default 0.2 on a terminal, :data:`EVERY_S` elsewhere.
    label : str
        Start of every line (e.g. the command).
    tty : bool, optional
        Redraw in place; default: whether ``stream`` is a terminal.
    clock : callable, optional
        Monotonic seconds (default the module's :data:`now`).
    """

    def __init__(self, stream=None, enabled: bool = True, width: int = 30,
                 min_interval: float | None = None, label: str = "",
                 tty: bool | None = None, clock=None):
        self.stream = sys.stderr if stream is None else stream
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty and isatty())
        self.tty = tty
        self.enabled = bool(enabled)
        self.width = int(width)
        self.min_interval = float((0.2 if tty else EVERY_S) if min_interval is None
                                  else min_interval)
        self.label = label
        self.clock = now if clock is None else clock
        self._t0 = self.clock()
        self._first = None   # (time, fraction) of the first update, for the ETA
        self._last = -math.inf
        self._drawn = False
        self._open = False   # a redrawn line not ended yet

    def render(self, info: dict) -> str:
        """The text of one line for an update dict."""
        phase = _PHASES.get(info.get("phase"), str(info.get("phase")))
        f = self._fraction(info)
        if f is None:
            bar, pct = " " * self.width, "   ?  "
        else:
            fill = int(round(f * self.width))
            bar, pct = "#" * fill + "." * (self.width - fill), f"{100 * f:5.1f}%"
        if info.get("total") is not None:
            count = f"{info.get('done', 0):,}/{info['total']:,} {info.get('unit', 'coll')}"
        else:
            count = f"{info.get('collisions', 0):,} coll"
        T = info.get("temperature")
        temp = f"  T={T:.4g}" if T is not None else ""
        head = f"{self.label}: " if self.label else ""
        return (f"{head}{phase:<9} [{bar}] {pct}  {count}{temp}  "
                f"elapsed {clock_text(info.get('wall_s'))}  "
                f"ETA {clock_text(info.get('eta_s'))}")

    @staticmethod
    def _fraction(info):
        f = info.get("fraction")
        if f is None and info.get("total"):
            f = info.get("done", 0) / info["total"]
        return None if f is None else min(1.0, max(0.0, float(f)))

    def __call__(self, info: dict) -> bool:
        """Show an update if it is due; returns False (never asks the run to stop)."""
        if not self.enabled:
            return False
        t = self.clock()
        f = self._fraction(info)
        if self._first is None and f is not None:
            self._first = (t, f)
        final = info.get("phase") == "done"
        if final:
            if not (self._drawn or self.tty or t - self._t0 >= FIRST_S):
                return False
        elif not self._drawn and not self.tty:
            if t - self._t0 < FIRST_S:
                return False
        elif t - self._last < self.min_interval:
            return False
        self._last = t
        info = dict(info)
        info.setdefault("wall_s", t - self._t0)
        if info.get("eta_s") is None and f is not None and self._first is not None \
                and f > self._first[1]:
            t1, f1 = self._first
            info["eta_s"] = (t - t1) * (1.0 - f) / (f - f1)
        if self.tty:
            self.stream.write("\r" + self.render(info) + "\x1b[K")
            self._open = True
        else:
            self.stream.write(self.render(info) + "\n")
        self._drawn = True
        if final:
            self.close()
        self.stream.flush()
        return False

    def say(self, text: str) -> None:
        """A line of its own (a phase that starts), ending a redrawn line first."""
        if not self.enabled:
            return
        self.close()
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End a redrawn line (once something was drawn)."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
