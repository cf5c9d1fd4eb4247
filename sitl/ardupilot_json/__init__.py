"""ArduPilot's JSON physics interface (``arducopter --model JSON``) served by the project's
6-DOF vehicle: the firmware is the autopilot, this package is its world."""
