"""Imports the built-in plugins so that they register themselves."""

from plugins.ground_effect import cheeseman_bennett, thesis

__all__ = ["cheeseman_bennett", "thesis"]
