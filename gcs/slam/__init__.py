"""Metric monocular SLAM (thesis 2.6.1, 5.2.2): ORB features, ground-plane initialisation from one
faultless altitude (eq. 2.8), tracking against its own map, keyframes, triangulation,
relocalisation. Entry point: :class:`MetricMonoSlam`."""

from gcs.slam.slam import MetricMonoSlam, SlamPose

__all__ = ["MetricMonoSlam", "SlamPose"]
