"""What the tests share: loopback ports, the project root, a lock-step SITL rig, a raw
MAVLink link peer, the ArduPilot firmware stand-in and the fuzzing budget."""
