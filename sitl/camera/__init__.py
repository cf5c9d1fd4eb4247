"""Simulated camera: pinhole model on a pitched mount, world renderer, MAVLink image stream."""
