"""Frame-by-frame GE detection: dense flow of consecutive 100x100 frames, the CNN, and a hold
over consecutive frames against the spurious switching the thesis saw (5.3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.ge_vision.flow_input import dense_flow, to_frame
from gcs.ge_vision.model import GeNet


class FrameHold:
    """Debounce of a per-frame decision: the flag turns on after ``on_frames`` positive frames
    in a row and off after ``off_frames`` negative frames in a row. Defaults 3 / 3: the best
    accuracy with recall above 0.9 on the validation flights (test flights not used)."""

    def __init__(self, on_frames: int = 3, off_frames: int = 3) -> None:
        if on_frames < 1 or off_frames < 1:
            raise ValueError(
                f"on_frames and off_frames must be >= 1, got {on_frames}, {off_frames}"
            )
        self.on_frames, self.off_frames = on_frames, off_frames
        self.reset()

    def reset(self) -> None:
        self.flag = False
        self._run = 0

    def update(self, positive: bool) -> bool:
        if positive == self.flag:
            self._run = 0
            return self.flag
        self._run += 1
        if self._run >= (self.off_frames if self.flag else self.on_frames):
            self.flag, self._run = positive, 0
        return self.flag


@dataclass(frozen=True, slots=True)
class VisionDetection:
    """probability: CNN P(GE) of the last flow (nan before the second frame); raw: it
    exceeds the threshold; flag: the held decision."""

    probability: float
    raw: bool
    flag: bool


class VisionGeDetector:
    """Feed camera frames in order; each call gives the detection for the flow into it."""

    def __init__(
        self,
        net: GeNet | None = None,
        threshold: float = 0.5,
        hold: FrameHold | None = None,
    ) -> None:
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {threshold}")
        self.net = GeNet.load() if net is None else net
        self.threshold = threshold
        self.hold = FrameHold() if hold is None else hold
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        self.hold.reset()
        self._prev = None

    def update(self, camera_image: np.ndarray) -> VisionDetection:
        """Detection for a rendered (or camera) gray/BGR frame of any size."""
        frame = to_frame(camera_image)
        prev, self._prev = self._prev, frame
        if prev is None:
            return VisionDetection(float("nan"), False, self.hold.flag)
        p = float(self.net.probability(dense_flow(prev, frame)))
        raw = p > self.threshold
        return VisionDetection(p, raw, self.hold.update(raw))
