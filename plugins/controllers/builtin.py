"""Imports the built-in plugins so that they register themselves."""

from plugins.controllers import ftc1, ftc2, multi, pd

__all__ = ["ftc1", "ftc2", "multi", "pd"]
