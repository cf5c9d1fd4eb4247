"""``gcs fly``: asyncio orchestration of one flight (link, frames, SLAM, detection, control)."""
