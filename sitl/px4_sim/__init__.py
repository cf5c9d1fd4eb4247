"""PX4's simulator interface (``simulator_mavlink``, MAVLink over TCP 4560 + instance) served by
the project's physics: real PX4 SITL firmware is the autopilot, this package is its world."""
