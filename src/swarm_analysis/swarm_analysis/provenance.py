"""What code a benchmark ran on: git HEAD and the modified files of the working tree."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

SOURCE_DIR = Path(__file__).resolve().parent


def code_state() -> dict[str, Any]:
    """Git HEAD and the modified/untracked files of the working tree the benchmark ran on."""
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(SOURCE_DIR), *args], capture_output=True, text=True, timeout=20,
                                  check=False).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    return {"head": git("rev-parse", "HEAD") or None, "dirty": git("status", "--porcelain").splitlines()}

