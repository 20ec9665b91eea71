"""Identifiers shared by the report modules (kept apart so that no two of them import each other)."""

from __future__ import annotations

__all__ = ["SCHEMA_ID"]

#: the ``schema`` field of every report
SCHEMA_ID = "rigid.report/1"
