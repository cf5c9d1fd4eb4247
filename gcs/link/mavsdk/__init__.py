"""The mavsdk backend (PX4 only): mavsdk's plugins behind the same facade, a service per file
(telemetry, action, offboard, setup), the raw messages re-published on a MessageBus."""
