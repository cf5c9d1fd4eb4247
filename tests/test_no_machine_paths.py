"""No file of the project names a path of the machine it was written on (the development
machine's work tree, its shared folders, a home directory): such a path means nothing to a user."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MACHINE_PATH = re.compile(
    "|".join(
        (
            r"(?<![\w.])/" + "work/",  # the development machine's work tree
            r"\.\./" + "shared/",  # its shared folder beside the checkout
            r"(?<![\w.])/" + r"home/\w",
            r"(?<![\w.])/" + "root/",
        )
    )
)


def tracked_text_files() -> list[Path]:
    names = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.split("\0")
    return [ROOT / n for n in names if n and (ROOT / n).is_file()]


def test_no_tracked_file_names_a_path_of_the_development_machine() -> None:
    found = []
    for path in tracked_text_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue  # images and other binaries
        for number, line in enumerate(text.splitlines(), 1):
            if MACHINE_PATH.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    assert found == []


def test_the_check_recognises_a_machine_path() -> None:
    assert MACHINE_PATH.search("see " + "/wor" + "k/fw/out/bin")
    assert MACHINE_PATH.search("the thesis in `../sha" + "red/seed/`")
    assert not MACHINE_PATH.search("tests write under tmp_path / 'work/'")
