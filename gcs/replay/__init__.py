"""``gcs replay``: a recorded flight's frames and telemetry through SLAM, detector and
controller again, without a vehicle."""
