"""JSON text that is always valid JSON: non-finite numbers become null (JSON has
no Infinity or NaN), numpy scalars and arrays become Python numbers and lists."""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["dumps", "finite_or_none"]


def finite_or_none(v: Any) -> Any:
    """A copy of v with every non-finite float replaced by None."""
    if isinstance(v, dict):
        return {k: finite_or_none(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite_or_none(x) for x in v]
    if hasattr(v, "tolist") and not isinstance(v, (str, bytes)):  # numpy scalar or array
        return finite_or_none(v.tolist())
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def dumps(v: Any, **kwargs) -> str:
    """json.dumps of finite_or_none(v); never prints Infinity or NaN."""
    return json.dumps(finite_or_none(v), allow_nan=False, **kwargs)
