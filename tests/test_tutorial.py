"""docs/tutorial.md, run as a reader would: every command, file and snippet, in order.

Blocks are read by their fence: ``toml`` is a file to save (the path named just before it,
"Save this as `PATH`"), ``sh`` commands run in bash, ``python`` a snippet, and ``text`` the
output the block before it prints. Each shown output line must appear in what the commands
printed, numbers aside (they hold timings, and rewards that a change of the controller may
move); the commands' exit status must be 0. A text block that follows prose shows an error
message, not a command's output, and is checked by the error tests instead.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
FENCE = re.compile(r"^( *)```(\w*)\n(.*?)^\1```\n", re.S | re.M)
SAVE = re.compile(r"Save this as `([^`]+)`")
NUMBER = re.compile(r"-?\d+(\.\d+)?")


def blocks(text: str) -> list[tuple[str, str, str]]:
    """``(language, body, prose before it)`` of every fenced block, in order."""
    out, end = [], 0
    for m in FENCE.finditer(text):
        out.append((m.group(2), m.group(3), text[end:m.start()]))
        end = m.end()
    return out


def shape(line: str) -> str:
    """A line with its numbers and runs of blanks normalised."""
    return " ".join(NUMBER.sub("#", line).split())


def test_the_tutorial_parses_into_the_expected_kinds_of_block() -> None:
    """The fence languages the runner relies on are there (a renamed fence would skip work)."""
    kinds = [lang for lang, _, _ in blocks(TUTORIAL.read_text())]
    assert {"sh", "toml", "python", "text"} == set(kinds)
    assert kinds.count("sh") >= 10 and kinds.count("toml") == 2
    assert shape("ran 40 in 4.9 s (8.10  missions/s)") == "ran # in # s (# missions/s)"


@pytest.mark.slow
def test_every_command_and_snippet_of_the_tutorial_runs(tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "MPLBACKEND": "Agg"}
    last: str | None = None
    for lang, body, prose in blocks(TUTORIAL.read_text()):
        if lang == "toml":
            (path,) = SAVE.findall(prose)[-1:]
            (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / path).write_text(body)
            last = None
        elif lang in ("sh", "python"):
            cmd = ["bash", "-e", "-c", body] if lang == "sh" else [sys.executable, "-c", body]
            run = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                                 timeout=900, check=False)
            assert run.returncode == 0, f"{body}\n{run.stdout}\n{run.stderr}"
            last = run.stdout + run.stderr
        elif lang == "text" and last is not None and not prose.strip():
            printed = {shape(line) for line in last.splitlines()}
            for line in body.splitlines():
                assert shape(line) in printed, f"shown but not printed: {line!r}\n{last}"
            last = None
        else:
            last = None
