"""Sim-to-real gap diagnoser: where the simulator disagrees with flight logs, which unmodelled
effect explains it, and how much of the gap the effect closes on withheld logs.

Pipeline: ``logs`` (load the flight-log contract) -> ``channels`` (residuals kept apart by
cause: dynamics, altimeter, vision, closed loop) -> ``where`` (binning + block-bootstrap
significance) -> ``fit`` (candidate effects from ``plugins/`` fitted on train logs, scored on
test logs) -> ``report`` (markdown, PNG, JSON). :mod:`lab.diagnose.gapbench` checks it blind on
simulated logs.
"""
