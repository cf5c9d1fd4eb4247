"""Outer-loop orchestration on the GCS: x-y/yaw hold and the safety guard that no controller
plugin can bypass."""
