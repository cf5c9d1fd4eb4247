"""Packages of the optional extras (pyproject.toml ``[project.optional-dependencies]``): import
one, or fail with a message that names the extra and the command that installs it.

Commands catch :class:`MissingExtraError` and exit 2 with its message; scripts (benchmarks,
fuzzing) wrap their ``main`` in :func:`main_needing_extras`.
"""

from __future__ import annotations

import functools
import importlib
import sys
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import TypeVar

EXTRAS: Mapping[str, tuple[str, str]] = {
    "rotorpy": ("bench", "rotorpy"),
    "torch": ("train", "PyTorch"),
    "ray": ("ray", "ray"),
    "atheris": ("fuzz", "atheris"),
}
"""Top-level module -> (extra, package) as pyproject.toml lists them."""

T = TypeVar("T")


class MissingExtraError(ImportError):
    """An optional package is not installed; the message says which extra installs it."""


def install_hint(module: str) -> str:
    """``pip install -e '.[EXTRA]'`` for ``module``'s extra (from the project's checkout)."""
    extra, _ = EXTRAS[module.split(".")[0]]
    return f"pip install -e '.[{extra}]'"


def import_extra(module: str, purpose: str) -> ModuleType:
    """``import module``; a :class:`MissingExtraError` saying "``purpose`` needs the optional
    extra ..." when it is not installed."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        extra, package = EXTRAS[module.split(".")[0]]
        raise MissingExtraError(
            f"{purpose} needs the optional extra '{extra}' ({package}), not installed: "
            f"{install_hint(module)}"
        ) from err


def main_needing_extras(main: Callable[[], T]) -> Callable[[], T]:
    """A script's ``main`` that prints a missing extra's message and exits 2 (no traceback)."""

    @functools.wraps(main)
    def run() -> T:
        try:
            return main()
        except MissingExtraError as err:
            print(err, file=sys.stderr)
            raise SystemExit(2) from None

    return run
