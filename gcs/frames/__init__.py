"""Camera frames for the ground station: MAVLink image-protocol reassembly or a video source."""
