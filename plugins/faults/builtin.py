"""Imports the built-in plugins so that they register themselves."""
# ruff: noqa: F401  (imported for their registration side effect)

import plugins.effects.altimeter_ge_bias  # registers the "ge_bias" fault too
import plugins.faults.no_fault
import plugins.faults.range_surface_jump
import plugins.faults.scheduled
import plugins.faults.stochastic_ge
