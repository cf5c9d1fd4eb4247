"""Offline SLAM evaluation on rendered flights: the SLAM of :mod:`gcs.slam` on frames of
:mod:`sitl.camera.renderer`."""
