"""The SITL's MAVLink side: links, telemetry streams, commands, parameters, and the PX4 and
ArduPilot personalities. The conventions the GCS's link uses too (URLs, NED frames, mode and
type_mask numbers, signing) are in :mod:`core.mavlink`."""
