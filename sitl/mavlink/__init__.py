"""The SITL's MAVLink side: links, telemetry streams, commands, parameters, and the PX4 and
ArduPilot personalities. Three modules here are the MAVLink conventions the GCS's link uses too:
:mod:`sitl.mavlink.urls` (connection URLs), :mod:`sitl.mavlink.frames` (the only z-up <-> NED
conversion) and :mod:`sitl.mavlink.encodings` (custom_mode and type_mask numbers)."""
