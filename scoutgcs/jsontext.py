"""Strict JSON text for ``--json``: no ``Infinity`` or ``NaN``, which strict parsers refuse.

Every command's machine-readable summary goes through :func:`dumps_json`, so a non-finite number
anywhere in it (an unbounded clearance, a height over open ground) becomes ``null`` in one place,
and numpy scalars and arrays become plain numbers and lists.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["dumps_json", "finite_or_null"]


def finite_or_null(value: Any) -> Any:
    """``value`` with every non-finite float (anywhere inside) replaced by None."""
    import numpy as np

    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): finite_or_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_null(v) for v in value]
    return value


def dumps_json(value: Any, **kwargs: Any) -> str:
    """Strict JSON text of ``value`` (non-finite numbers become null)."""
    return json.dumps(finite_or_null(value), allow_nan=False, **kwargs)
