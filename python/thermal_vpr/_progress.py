"""Progress of long jobs (vocabulary training, indexing, studies, world generation).

A job's ``progress`` argument is one of

* ``None`` (the default): tqdm bars on standard error if tqdm is installed, else nothing;
* ``False``: nothing;
* a callable ``progress(event)``, called with a :class:`ProgressEvent` from whichever thread
  made progress (the library calls it with the GIL held; keep it quick).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple, Union


@dataclass(frozen=True)
class ProgressEvent:
    """One progress report: ``done`` of ``total`` units of ``stage`` (of ``task``, if any).
    The last report of a stage has ``done == total``."""

    task: Optional[str]
    stage: str
    done: int
    total: int


ProgressArg = Union[None, bool, Callable[[ProgressEvent], object]]


class _TqdmBars:
    """One tqdm bar per (task, stage), closed when the stage completes."""

    def __init__(self, tqdm) -> None:
        self._tqdm = tqdm
        self._bars: Dict[Tuple[Optional[str], str], object] = {}

    def __call__(self, event: ProgressEvent) -> None:
        key = (event.task, event.stage)
        bar = self._bars.get(key)
        if bar is None:
            desc = event.stage if event.task is None else f"{event.task}: {event.stage}"
            bar = self._tqdm(total=event.total, desc=desc, leave=False)
            self._bars[key] = bar
        bar.n = event.done
        bar.refresh()
        if event.done >= event.total:
            bar.close()
            del self._bars[key]

    def close(self) -> None:
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()


def resolve(progress: ProgressArg):
    """The callable the library reports to, or ``None`` for no reports (see the module
    docstring)."""
    if progress is False:
        return None
    if progress is None or progress is True:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            return None
        return _TqdmBars(tqdm)
    if not callable(progress):
        raise TypeError("progress must be None, False or a callable taking a ProgressEvent")
    return progress
