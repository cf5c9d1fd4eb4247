"""Imports the built-in plugins so that they register themselves."""

from plugins.detectors import kalman, residual

__all__ = ["kalman", "residual"]
