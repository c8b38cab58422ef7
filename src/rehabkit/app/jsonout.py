"""JSON out of the console: never NaN or infinity (they are not JSON), compact, in one place."""

from __future__ import annotations

import json
import logging
import math
from typing import Any

__all__ = ["dumps", "finite"]

log = logging.getLogger("rehabkit.app")


def finite(value: Any) -> tuple[Any, int]:
    """``value`` with every non-finite float replaced by None, and how many were."""
    if isinstance(value, float):
        return (value, 0) if math.isfinite(value) else (None, 1)
    if isinstance(value, dict):
        out, n = {}, 0
        for k, v in value.items():
            out[k], m = finite(v)
            n += m
        return out, n
    if isinstance(value, (list, tuple)):
        out, n = [], 0
        for v in value:
            w, m = finite(v)
            out.append(w)
            n += m
        return out, n
    return value, 0


def dumps(content: Any, what: str = "a response") -> bytes:
    """Compact UTF-8 JSON of ``content``; a NaN or infinity becomes ``null`` and is logged (a library gap)."""
    try:
        return json.dumps(content, ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode("utf-8")
    except ValueError:
        clean, count = finite(content)
        log.warning("%d non-finite numbers written as null in %s", count, what)
        return json.dumps(clean, ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode("utf-8")
