"""The pymavlink backend (PX4 and ArduPilot): one MAVLink connection shared by a service per
file (telemetry, action, offboard, setup; commands and parameters beneath them)."""
