"""Reading JSON documents (``.plan``, ``.geojson``, path ``.json``) with one-line errors.

Each message says where the text stops making sense (line and column) or which value has the
wrong JSON type, so the caller only has to put the file name in front.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from scoutgcs.errors import MissionFormatError
from scoutgcs.inputs import loads_json


def json_object(value: object, where: str) -> Mapping[str, Any]:
    """``value`` if it is a JSON object, else an error naming ``where`` and what it was."""
    if not isinstance(value, dict):
        raise MissionFormatError(f"{where}: expected a JSON object, got {type(value).__name__}")
    return value


def parse_json_object(text: str, expected: str) -> Mapping[str, Any]:
    """Parse ``text`` as one JSON object; ``expected`` says what the file should have been."""
    if not text.strip():
        raise MissionFormatError(f"empty file, expected {expected}")
    try:
        root = loads_json(text, error=MissionFormatError)
    except json.JSONDecodeError as exc:
        raise MissionFormatError(
            f"line {exc.lineno} column {exc.colno}: not valid JSON ({exc.msg})"
        ) from None
    return json_object(root, expected)
