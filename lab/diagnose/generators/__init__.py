"""Flight-log generators this project did not write (rotorpy, ArduPilot SITL's own physics),
with a withheld effect, for gap-bench cases scored apart from the project's own simulator."""
