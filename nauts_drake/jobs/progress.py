"""One progress bar for the jobs (tqdm on stderr: rate and time left), silent when not wanted."""

from __future__ import annotations

import sys


class ProgressBar:
    def __init__(self, total: int, unit: str, enabled: bool = True, initial: int = 0,
                 label: str | None = None):
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=min(initial, total), unit=unit, desc=label,
                             file=sys.stderr, dynamic_ncols=True, smoothing=0.1)

    def SetTo(self, value: int, note: str = "") -> None:
        """Moves the bar to `value` (never back), with a note after it."""
        if self._bar is not None:
            self._bar.update(max(0, min(value, self._bar.total) - self._bar.n))
            if note:
                self._bar.set_postfix_str(note, refresh=True)

    def Advance(self, note: str = "") -> None:
        if self._bar is not None:
            self.SetTo(self._bar.n + 1, note)

    def Close(self) -> None:
        if self._bar is not None:
            self._bar.close()
