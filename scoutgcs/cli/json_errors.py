"""The one JSON error object a failed ``--json`` command prints on stdout.

Every command fails the same way (:func:`scoutgcs.cli.main` prints it), so a script reading
stdout always gets one strict JSON object::

    {"ok": false, "status": "invalid_input", "exit_code": 3, "error": "<the error line>"}

``status`` names the exit code (``usage_error``, ``invalid_input``, ``infeasible``,
``link_failed``, ``interrupted``); ``error`` is the line stderr shows after ``scoutgcs: error:``.
A command that knows more about its failure (``plan``: its metrics, the partial path it drew)
attaches that summary to the error with :func:`with_summary`; its keys join the object, and may
name a more precise ``status`` (``stuck``, ``output_failed``), but never change ``ok``,
``exit_code`` or ``error``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

from scoutgcs.errors import (
    EXIT_BAD_INPUT,
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_LINK,
    EXIT_USAGE,
    ScoutError,
)

__all__ = ["STATUS_BY_CODE", "error_document", "summary_of", "with_summary"]

STATUS_BY_CODE = {
    EXIT_USAGE: "usage_error",
    EXIT_BAD_INPUT: "invalid_input",
    EXIT_INFEASIBLE: "infeasible",
    EXIT_LINK: "link_failed",
    EXIT_INTERRUPTED: "interrupted",
}

_SUMMARY_ATTR = "_scoutgcs_json_summary"

E = TypeVar("E", bound=ScoutError)


def with_summary(exc: E, summary: Mapping[str, Any]) -> E:
    """``exc``, carrying what the command's ``--json`` summary says about the failure."""
    setattr(exc, _SUMMARY_ATTR, dict(summary))
    return exc


def summary_of(exc: BaseException) -> Mapping[str, Any]:
    """The summary :func:`with_summary` attached to ``exc`` (empty if none)."""
    summary = getattr(exc, _SUMMARY_ATTR, None)
    return summary if isinstance(summary, dict) else {}


def error_document(
    code: int, message: str, summary: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The error object for exit ``code`` and the one-line ``message``."""
    document: dict[str, Any] = {"ok": False, "status": STATUS_BY_CODE.get(code, "failed")}
    document.update(summary or {})
    document.update(ok=False, exit_code=code, error=message)
    return document
