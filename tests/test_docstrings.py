"""The public API's docstrings follow numpydoc: every argument documented, every return value described.

The public API is what the packages export (their ``__all__``), with the public methods of the
exported classes. The checks are numpydoc's validation codes below; the ones left out (extended
summary, "See Also", examples) are style choices, not omissions.
"""

from __future__ import annotations

import importlib
import inspect

import pytest
from numpydoc.validate import validate

PACKAGES = (
    "sailopt", "sailopt.weather", "sailopt.boat", "sailopt.routing", "sailopt.control", "sailopt.local",
    "sailopt.sim", "sailopt.closed_loop", "sailopt.plotting",
)
CHECKS = {
    "GL08": "has a docstring",
    "PR01": "documents every parameter",
    "PR02": "documents no parameter it does not take",
    "PR04": "gives each parameter a type",
    "PR07": "describes each parameter",
    "RT01": "has a Returns section when it returns something",
    "RT03": "describes its return value",
    "SS01": "has a summary line",
}


def _public_objects() -> list[str]:
    names = []
    for package in PACKAGES:
        module = importlib.import_module(package)
        for name in module.__all__:
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            qualified = f"{obj.__module__}.{obj.__qualname__}"
            names.append(qualified)
            if inspect.isclass(obj) and not issubclass(obj, BaseException):
                for member, value in vars(obj).items():
                    if not member.startswith("_") and (
                            inspect.isfunction(value) or isinstance(value, classmethod | staticmethod)):
                        names.append(f"{qualified}.{member}")
    return sorted(set(names))


PUBLIC = _public_objects()


def test_the_public_api_is_found() -> None:
    assert len(PUBLIC) > 100
    assert "sailopt.routing.planner.plan_route" in PUBLIC


@pytest.mark.parametrize("name", PUBLIC)
def test_docstring(name: str) -> None:
    problems = [f"{code} ({CHECKS[code]}): {message}" for code, message in validate(name)["errors"] if code in CHECKS]
    assert not problems, "\n".join(problems)
