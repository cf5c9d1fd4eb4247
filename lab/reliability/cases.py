"""The chaos matrix: loss 0/5/20/40 % (on everything, and with the image stream on a link of
its own), delay up to 200 ms, loss bursts, duplicates/reordering/corruption, blackouts of
0.5-5 s, and camera faults. Times are simulation seconds from the proxy's start; the faults
start at :data:`FAULT_AT_S`, inside the hold at the low reference of the default mission."""

from __future__ import annotations

from lab.chaos.camera import IMAGE_IDS, CameraFaultSpec
from lab.chaos.spec import ChaosSpec, Window
from lab.reliability.flight import ChaosCase

FAULT_AT_S = 23.0
"""Vehicle seconds from the first datagram: mid-hold (gcs fly's preflight takes ~5 s first)."""


def _blackout(duration_s: float) -> ChaosCase:
    return ChaosCase(
        f"blackout {duration_s:g} s", ChaosSpec(blackouts=(Window(FAULT_AT_S, duration_s),))
    )


def _loss(p: float, video_spared: bool) -> ChaosCase:
    name = f"loss {100 * p:g} %" + (" (video link spared)" if video_spared else "")
    return ChaosCase(name, ChaosSpec(drop=p, exempt_ids=IMAGE_IDS if video_spared else frozenset()))


MATRIX: tuple[ChaosCase, ...] = (
    ChaosCase("clean"),
    *(_loss(p, False) for p in (0.05, 0.2, 0.4)),
    *(_loss(p, True) for p in (0.05, 0.2, 0.4)),
    ChaosCase("delay 50±20 ms", ChaosSpec(delay_s=0.05, jitter_s=0.02)),
    ChaosCase("delay 200±50 ms", ChaosSpec(delay_s=0.2, jitter_s=0.05)),
    ChaosCase("loss bursts 0.2 /s, mean 0.3 s", ChaosSpec(burst_rate_hz=0.2, burst_s=0.3)),
    ChaosCase("dup 5 %, reorder 5 %, corrupt 1 %", ChaosSpec(dup=0.05, reorder=0.05, corrupt=0.01)),
    ChaosCase(
        "issue example (video spared): drop 20 %, dup 5 %, reorder 5 %, 20±10 ms, corrupt 1 %, "
        "blackout 2 s",
        ChaosSpec(
            drop=0.2,
            dup=0.05,
            reorder=0.05,
            delay_s=0.02,
            jitter_s=0.01,
            corrupt=0.01,
            blackouts=(Window(FAULT_AT_S, 2.0),),
            exempt_ids=IMAGE_IDS,
        ),
    ),
    *(_blackout(d) for d in (0.5, 1.0, 2.0, 5.0)),
    ChaosCase("camera frozen 3 s", camera=CameraFaultSpec(freeze=(Window(FAULT_AT_S, 3.0),))),
    ChaosCase("camera black 2 s", camera=CameraFaultSpec(black=(Window(FAULT_AT_S, 2.0),))),
    ChaosCase("camera chunk loss 2 %", camera=CameraFaultSpec(chunk_loss=0.02)),
    ChaosCase("camera stops", camera=CameraFaultSpec(stop=(Window(FAULT_AT_S, 1e6),))),
)

SMOKE = ChaosCase(
    "smoke: loss 5 % (video spared), blackout 0.7 s, then blackout 2.5 s",
    ChaosSpec(
        drop=0.05,
        blackouts=(Window(21.0, 0.7), Window(27.0, 2.5)),
        exempt_ids=IMAGE_IDS,
    ),
)
"""The small chaos flight of CI: the guard holds and resumes after the short blackout; the
long one outlasts COM_OF_LOSS_T, so the SITL's failsafe holds and the mission ends landing."""
