"""Imports the built-in plugins so that they register themselves."""

from plugins.ground_effect import (
    cheeseman_bennett,
    cheeseman_bennett_forward,
    exponential,
    hayden,
    kan,
    no_ground_effect,
    sanchez_cuevas,
    thesis,
)

__all__ = [
    "cheeseman_bennett",
    "cheeseman_bennett_forward",
    "exponential",
    "hayden",
    "kan",
    "no_ground_effect",
    "sanchez_cuevas",
    "thesis",
]
