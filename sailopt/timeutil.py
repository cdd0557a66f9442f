"""UTC time parsing and formatting at sailopt's edges.

Inside the library times are ``numpy.datetime64`` in UTC without a zone, or float seconds since
1970-01-01T00:00Z.
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np


def parse_utc(text: str) -> np.datetime64:
    """Parse an ISO 8601 date-time into a UTC ``datetime64[s]``.

    A time without an offset is taken as UTC; ``Z`` and ``±HH:MM`` offsets are honoured.

    Raises
    ------
    ValueError
        If ``text`` is not an ISO 8601 date or date-time.
    """
    cleaned = text.strip()
    if cleaned.endswith(("Z", "z")):
        cleaned = cleaned[:-1] + "+00:00"
    try:
        moment = datetime.fromisoformat(cleaned)
    except ValueError:
        raise ValueError(f"not an ISO 8601 time: {text!r} (expected e.g. 2026-03-04T06:00Z)") from None
    if moment.tzinfo is not None:
        moment = moment.astimezone(UTC).replace(tzinfo=None)
    return np.datetime64(moment, "s")


def format_utc(moment: np.datetime64) -> str:
    """Format a UTC ``datetime64`` as ISO 8601 with a ``Z`` suffix, to the second."""
    return str(np.datetime64(moment, "s")) + "Z"
