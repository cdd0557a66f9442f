"""Exception hierarchy of sailopt, and how its messages spell a user's values. Imports nothing.

Every error raised on purpose by the library derives from :class:`SailoptError` and from the
built-in exception that best describes it, so callers can catch either.
"""


def file_value(value: object) -> str:
    """``value``, read from a TOML or JSON file, spelled for a message as such files spell it
    (``true``, ``false``, ``null``, ``"text"``), numbers and lists as Python prints them."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    return repr(value)


class SailoptError(Exception):
    """Root of all sailopt errors; the CLI turns it into one line on stderr and exit code 2."""


class ArgumentError(SailoptError, ValueError):
    """An argument is malformed or out of range; the message names it as the caller wrote it."""


class ArgumentTypeError(ArgumentError, TypeError):
    """An argument is of the wrong type (an :class:`ArgumentError` that is also a ``TypeError``)."""


class WeatherDataError(SailoptError, ValueError):
    """A forecast file is missing, unreadable, corrupt, incomplete or inconsistent."""


class OutOfDomainError(SailoptError, ValueError):
    """A query point lies outside a forecast's grid or time span."""


class PolarError(SailoptError, ValueError):
    """A polar table is malformed; the message names the file and line."""


class NoRouteError(SailoptError, RuntimeError):
    """No route exists between the requested points with the given data."""


class CodegenError(SailoptError, RuntimeError):
    """Generating or compiling C code failed."""
