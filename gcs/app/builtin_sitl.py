"""Start the built-in SITL as a child process for ``gcs fly``: ``python -m sitl`` (the ``sitl``
console script) is the one entry point; the ground station never imports the simulator."""

from __future__ import annotations

import asyncio
import contextlib
import socket
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from core.settings import Settings

SITL_COMMAND = (sys.executable, "-m", "sitl")
"""The simulator process's command line (before its options)."""


def free_udp_port() -> int:
    """A UDP port on loopback that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class BuiltinSitl:
    """The simulator process. Its stdout/stderr go to ``log_path``; ``gcs_url`` is where the
    ground station listens (the SITL sends there, PX4-style)."""

    def __init__(self, process: asyncio.subprocess.Process, gcs_url: str, log_path: Path) -> None:
        self.process = process
        self.gcs_url = gcs_url
        self.log_path = log_path

    @classmethod
    async def start(
        cls,
        settings: Settings,
        seed: int,
        run_dir: Path,
        port: int | None = None,
        urls: Sequence[str] = (),
    ) -> BuiltinSitl:
        """Start the SITL sending to ``udpin`` ``port`` (default: a free one); ``urls``, when
        given, replace its link (e.g. ``udpout`` to a chaos proxy in front of ``port``)."""
        port = port or free_udp_port()
        run_dir.mkdir(parents=True, exist_ok=True)
        config_path = run_dir / "sitl-config.yaml"
        config_path.write_text(
            yaml.safe_dump(settings.model_dump(mode="json"), sort_keys=False), encoding="utf-8"
        )
        log_path = run_dir / "sitl.log"
        log = log_path.open("wb")
        process = await asyncio.create_subprocess_exec(
            *SITL_COMMAND,
            "--config",
            str(config_path),
            "--seed",
            str(seed),
            *[arg for url in urls or [f"udpout://127.0.0.1:{port}"] for arg in ("--url", url)],
            stdout=log,
            stderr=asyncio.subprocess.STDOUT,
        )
        log.close()
        return cls(process, f"udpin://127.0.0.1:{port}", log_path)

    async def stop(self, timeout_s: float = 5.0) -> int | None:
        """Terminate (then kill) the process; returns its exit code."""
        if self.process.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                self.process.terminate()
            try:
                await asyncio.wait_for(self.process.wait(), timeout_s)
            except TimeoutError:
                with contextlib.suppress(ProcessLookupError):
                    self.process.kill()
                await self.process.wait()
        return self.process.returncode
