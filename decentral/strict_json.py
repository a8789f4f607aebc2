"""JSON outputs are strict JSON: a value that is not a finite number (an undefined interval, the spread of one
episode) is written as null, never as `NaN`/`Infinity`, which `json.loads` of other languages (and `jq`) refuse."""

from __future__ import annotations

import json
import math
from typing import Any


def finite(value: Any) -> Any:
    """`value` with every non-finite float (NaN, +-inf) replaced by None, through dicts, lists and tuples."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def dumps(value: Any, **kwargs) -> str:
    """`json.dumps` of `finite(value)` with `allow_nan=False` (so a NaN that slipped through fails here, not in a
    reader)."""
    return json.dumps(finite(value), allow_nan=False, **kwargs)
