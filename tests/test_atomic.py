"""Tests of the shared atomic write: complete files or none, and cleanup after killed writers."""

from __future__ import annotations

import os
import signal
import socket
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from coachgan_envs.atomic import atomic_write


def test_write_creates_parents_replaces_the_target_and_leaves_nothing_else(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "results.json"
    for text in (b"old", b"new"):
        with atomic_write(target) as f:
            f.write(text)
    assert target.read_bytes() == b"new"
    assert os.listdir(target.parent) == ["results.json"]
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_failed_write_keeps_the_old_file_and_removes_the_temp_file(tmp_path: Path) -> None:
    target = tmp_path / "model.pt"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="interrupted"):
        with atomic_write(target) as f:
            f.write(b"half of the new")
            (temp,) = [name for name in os.listdir(tmp_path) if name != "model.pt"]
            assert temp.startswith(f".model.pt.{socket.gethostname()}.{os.getpid()}.")
            assert temp.endswith(".tmp.pt")
            raise RuntimeError("interrupted")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["model.pt"]


_KILLED_WRITE = """
import sys, time
from coachgan_envs.atomic import atomic_write

with atomic_write(sys.argv[1]) as f:
    f.write(b"x" * 1000)
    f.flush()
    print("writing", flush=True)
    time.sleep(60)
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_kill_mid_write_keeps_the_target_and_the_next_write_cleans_up(
    tmp_path: Path, sig: int
) -> None:
    target = tmp_path / "figure.png"
    target.write_bytes(b"old")
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITE, str(target)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline() == "writing\n"
    finally:
        proc.send_signal(sig)
        proc.wait(timeout=30)
    assert target.read_bytes() == b"old"
    (left,) = [name for name in os.listdir(tmp_path) if name != "figure.png"]
    assert left.startswith(f".figure.png.{socket.gethostname()}.{proc.pid}.")
    assert left.endswith(".tmp.png") and (tmp_path / left).stat().st_size == 1000

    with atomic_write(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new"
    assert os.listdir(tmp_path) == ["figure.png"]


def test_a_live_writers_temp_file_is_left_alone(tmp_path: Path) -> None:
    live = tmp_path / f".log.txt.{socket.gethostname()}.{os.getppid()}.k2x_9q.tmp.txt"
    live.write_bytes(b"partial")
    with atomic_write(tmp_path / "log.txt") as f:
        f.write(b"done")
    assert sorted(os.listdir(tmp_path)) == sorted(["log.txt", live.name])
