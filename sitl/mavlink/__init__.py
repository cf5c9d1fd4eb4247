"""The SITL's MAVLink side: links, telemetry streams, commands, parameters, and the PX4 and
ArduPilot personalities. The z-up <-> NED conversion lives in :mod:`sitl.mavlink.frames` only."""
