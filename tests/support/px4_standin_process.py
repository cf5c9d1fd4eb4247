"""PX4 STAND-IN as a process (not PX4): what ``px4 -d -w DIR ETC`` looks like from outside, for
tests of starting and stopping firmware without the binary. It connects to the simulator on
TCP 4560 as PX4 does, prints PX4's start-up line, answers every frame with idle actuator
controls until the connection closes or SIGTERM, and records its PX4_PARAM_* environment in
``DIR/params.txt``."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.support.px4_standin import Px4StandIn


def main() -> int:
    workdir = Path(sys.argv[sys.argv.index("-w") + 1])
    params = sorted(f"{k}={v}" for k, v in os.environ.items() if k.startswith("PX4_PARAM_"))
    (workdir / "params.txt").write_text("\n".join(params) + "\n")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    px4 = Px4StandIn(("127.0.0.1", 4560), timeout_s=30.0)
    px4.frame()
    print("INFO  [init] Startup script returned successfully", flush=True)
    try:
        while True:
            px4.step([0.0] * 4, armed=False)
    except (ConnectionError, OSError):
        return 0


if __name__ == "__main__":
    sys.exit(main())
