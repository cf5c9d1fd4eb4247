"""The MAVLink conventions both ends use: :mod:`core.mavlink.urls` (connection URLs),
:mod:`core.mavlink.frames` (the only z-up <-> NED conversion), :mod:`core.mavlink.encodings`
(custom_mode and type_mask numbers, camera components, streamable messages) and
:mod:`core.mavlink.signing` (MAVLink 2 message signing)."""
