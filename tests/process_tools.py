"""Test support: the processes a command started, read from /proc (Linux)."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path


def descendants(pid: int) -> set[int]:
    """Every process below pid (from /proc: the parent of each)."""
    parents = {}
    for d in filter(str.isdigit, os.listdir("/proc")):
        try:
            parents[int(d)] = int(Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            pass
    found, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parents.items() if p in frontier} - found
        found |= frontier
    return found


def running(pids: set[int]) -> set[int]:
    """Those of pids that still run (not ended, not a zombie)."""
    alive = set()
    for pid in pids:
        try:
            if "zombie" not in Path(f"/proc/{pid}/status").read_text().lower():
                alive.add(pid)
        except OSError:
            pass
    return alive


def mentioning(text: str) -> list[int]:
    """The processes whose command line holds text."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if text.encode() in Path(f"/proc/{pid}/cmdline").read_bytes():
                found.append(int(pid))
        except OSError:
            pass
    return found


def until(condition, timeout: float, every: float = 0.05) -> bool:
    """Wait until condition() holds, at most timeout seconds; whether it did."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(every)
    return True


def tree_rss(pid: int) -> int:
    """Bytes resident in the process pid and all its descendants now (VmRSS from /proc; a page
    shared after fork counts once per process, so this bounds the tree's memory from above)."""
    total = 0
    for p in {pid, *descendants(pid)}:
        try:
            with open(f"/proc/{p}/status") as f:
                total += next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))
        except (OSError, StopIteration):
            pass  # ended meanwhile, or a zombie
    return total


def peak_tree_rss(cmd: list[str], every: float = 0.1, **kwargs) -> tuple[int, subprocess.CompletedProcess]:
    """Run cmd, sampling its process tree's resident memory every `every` s: (the peak, the run)."""
    peak = 0
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs) as proc:
        while proc.poll() is None:
            peak = max(peak, tree_rss(proc.pid))
            time.sleep(every)
        out, err = proc.communicate()
    return peak, subprocess.CompletedProcess(cmd, proc.returncode, out, err)
