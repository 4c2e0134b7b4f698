"""The JSON record of what the mock holds, written for tests to compare.

Also owns the event log: short strings of what happened, kept bounded so a
long fault-injection run cannot grow memory or the dump without limit.
"""

from __future__ import annotations

import collections
import json
import math
import os
import tempfile
from typing import Any, Iterable

MAX_EVENTS = 2000


class EventLog:
    """Recent protocol events and named counters."""

    def __init__(self, limit: int = MAX_EVENTS, echo=None) -> None:
        self._echo = echo
        self._events: collections.deque[str] = collections.deque(maxlen=limit)
        self.dropped = 0
        self.counters: collections.Counter[str] = collections.Counter()

    def add(self, text: str) -> None:
        if len(self._events) == self._events.maxlen:
            self.dropped += 1
        self._events.append(text)
        if self._echo is not None:
            self._echo(text)

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] += n

    @property
    def events(self) -> list[str]:
        return list(self._events)


def json_safe(value: Any) -> Any:
    """NaN and infinities have no JSON spelling: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json_atomic(path: str, data: Any) -> None:
    """Write via a temporary file in the same folder and rename, so a reader
    never sees a half-written file."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(json_safe(data), f, indent=1, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def items_json(items: Iterable) -> list[dict]:
    return [item.to_json() for item in items]
