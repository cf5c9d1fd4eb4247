"""The project's physics as the world of a real firmware, parts shared by both bridges: the
ArduPilot JSON interface (:mod:`sitl.ardupilot_json`) and PX4's simulator interface
(:mod:`sitl.px4_sim`). The firmware is the autopilot; these modules are its world."""
