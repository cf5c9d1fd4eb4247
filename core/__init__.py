"""What the ground station and the simulator share, so that neither imports the other: the
MAVLink vocabulary (:mod:`core.mavlink`: URLs, NED frames, modes and type masks, signing), the
camera model and the image stream's erasure code (:mod:`core.camera`), the vertical-velocity PI
of the autopilot's inner loop (:mod:`core.vertical_pi`), and the settings schema with its YAML
reading (:mod:`core.settings`, :mod:`core.vehicle_settings`, :mod:`core.yaml_input`). It
imports only ``plugins``."""
