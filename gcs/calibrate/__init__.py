"""``gcs calibrate``: the camera's lens from chessboard or ChArUco views, written as YAML."""
