"""The sweep runner: the same results serial or on Ray, kept runs, retried workers, Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import run_benchmark

from benchmarks.sweep import Run, SweepOptions, as_json, run_grid

ray = pytest.importorskip("ray")  # the test extra installs it
# Ray's workers get this module's functions by value: tests/ is not importable there
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

RAY = SweepOptions(ray_cpus=2, retries=2)


def square(x: int, marks: str, seconds: float = 0.0, interrupt_at: int | None = None) -> dict:
    """A run that notes each start (its pid) in ``marks/x.pids`` and returns numpy values."""
    with (Path(marks) / f"{x}.pids").open("a") as f:
        f.write(f"{os.getpid()}\n")
    if x == interrupt_at:
        raise KeyboardInterrupt
    time.sleep(seconds)
    return {"x": x, "square": np.int64(x * x), "halves": np.arange(2) / 2}


def starts(marks: Path, x: int) -> list[int]:
    path = marks / f"{x}.pids"
    return [int(line) for line in path.read_text().split()] if path.exists() else []


def grid(marks: Path, xs=(0, 1, 2), **kwargs) -> list[Run]:
    return [Run(f"x/{x}", square, dict(x=x, marks=str(marks), **kwargs)) for x in xs]


def test_serial_keeps_every_run_and_a_rerun_runs_only_the_missing_ones(tmp_path, capsys):
    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    first = run_grid(grid(marks), out, SweepOptions(serial=True))
    assert first == {f"x/{x}": {"x": x, "square": x * x, "halves": [0.0, 0.5]} for x in range(3)}
    record = json.loads((out / "runs" / "x" / "1.json").read_text())
    assert record["kwargs"] == {"x": 1, "marks": str(marks)} and record["result"] == first["x/1"]
    assert record["function"] == f"{__name__}.square" and record["ray_node"] is None

    (out / "runs" / "x" / "1.json").unlink()
    again = run_grid(grid(marks), out, SweepOptions(serial=True))
    assert again == first
    assert [len(starts(marks, x)) for x in range(3)] == [1, 2, 1]
    assert "3 runs, 2 kept from earlier, 1 to run" in capsys.readouterr().out


def test_a_kept_run_of_other_arguments_is_refused(tmp_path):
    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    run_grid(grid(marks, xs=(0,)), out, SweepOptions(serial=True))
    with pytest.raises(ValueError, match=r"x/0.*other arguments.*another --out"):
        run_grid(grid(marks, xs=(0,), seconds=0.5), out, SweepOptions(serial=True))
    (out / "runs" / "x" / "0.json").write_text(json.dumps({"kwargs": {}}))
    with pytest.raises(ValueError, match="not a run file of this version"):
        run_grid(grid(marks, xs=(0,)), out, SweepOptions(serial=True))


def test_ctrl_c_in_a_serial_sweep_keeps_the_finished_runs(tmp_path, capsys):
    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    with pytest.raises(SystemExit) as stopped:
        run_grid(grid(marks, interrupt_at=1), out, SweepOptions(serial=True))
    assert stopped.value.code == 130
    assert sorted(p.name for p in (out / "runs" / "x").iterdir()) == ["0.json"]
    assert "1 of 3 runs finished" in capsys.readouterr().out


def test_bad_runs_and_options_are_refused():
    with pytest.raises(ValueError, match="relative file name"):
        Run("../up", square)
    with pytest.raises(ValueError, match="kwargs must be JSON"):
        Run("a", square, dict(x=object()))
    with pytest.raises(ValueError, match="unique"):
        run_grid([Run("a", square), Run("a", square)], None)
    with pytest.raises(ValueError, match="ray_cpus must be >= 1"):
        SweepOptions(ray_cpus=0)
    with pytest.raises(ValueError, match="not with ray_address"):
        SweepOptions(ray_address="auto", ray_cpus=2)
    with pytest.raises(TypeError, match="run 'a' returned object"):
        as_json({"bad": object()}, "a")


def test_ray_retries_a_run_whose_worker_is_killed(tmp_path):
    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    runs = grid(marks, seconds=4.0)

    def kill_the_first_worker() -> None:
        while not starts(marks, 0):
            time.sleep(0.05)
        os.kill(starts(marks, 0)[0], signal.SIGKILL)

    killer = threading.Thread(target=kill_the_first_worker, daemon=True)
    killer.start()
    results = run_grid(runs, out, RAY)
    killer.join(timeout=1)
    assert results == run_grid(runs, out, SweepOptions(serial=True))  # all kept
    assert len(starts(marks, 0)) == 2 and starts(marks, 1) and starts(marks, 2)
    records = [json.loads(p.read_text()) for p in sorted((out / "runs" / "x").iterdir())]
    assert len(records) == 3 and all(record["ray_node"] for record in records)


def test_ctrl_c_in_a_ray_sweep_cancels_the_rest_and_keeps_the_finished(tmp_path):
    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    runs = [Run("quick", square, dict(x=0, marks=str(marks)))] + grid(marks, (1, 2), seconds=30)

    def interrupt_after_the_first() -> None:
        while not (out / "runs" / "quick.json").exists():
            time.sleep(0.05)
        time.sleep(1.0)  # the sweep waiting on the other runs
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C

    before = signal.getsignal(signal.SIGINT)  # SIG_IGN in a full test run, set by some library
    threading.Thread(target=interrupt_after_the_first, daemon=True).start()
    start = time.perf_counter()
    with pytest.raises(SystemExit) as stopped:
        run_grid(runs, out, SweepOptions(ray_cpus=1))
    assert stopped.value.code == 130 and time.perf_counter() - start < 25
    assert [p.name for p in (out / "runs").glob("**/*.json")] == ["quick.json"]
    assert not ray.is_initialized()
    assert signal.getsignal(signal.SIGINT) == before  # given back


def test_the_benchmark_grid_gives_the_same_results_serial_and_on_ray(tmp_path):
    """A tiny ModelBasedDDPG-vs-DDPG grid: the same results.json (timings apart) and curves."""
    tiny = [
        "--envs", "Pendulum-v1", "--algos", "ModelBasedDDPG", "DDPG", "--seeds", "0", "1",
        "--steps", "300", "--eval-freq", "100", "--eval-episodes", "1",
        "--common-kwargs", '{"learning_starts": 100, "policy_kwargs": {"net_arch": [16]}}',
        "--mbddpg-kwargs", '{"model_warmup_steps": 10, "policy_kwargs": {"model_net_arch": [16]}}',
    ]  # fmt: skip
    outcomes = {}
    for mode in ("--serial", "--ray-cpus=2"):
        out = tmp_path / mode.strip("-")
        results = run_benchmark("mbddpg_vs_ddpg", out, *tiny, mode)
        for per_algo in results.values():
            for res in per_algo.values():
                assert len(res.pop("seconds_per_step")) == 2
        curves = json.loads((out / "curves.json").read_text())["curves"]
        outcomes[mode] = results, curves
    (serial, serial_curves), (on_ray, ray_curves) = outcomes.values()
    assert serial == on_ray and serial_curves == ray_curves
    assert all(len(curve) == 3 for per_algo in ray_curves.values() for curve in per_algo["DDPG"])


@pytest.mark.slow  # two Ray instances start: about 45 s
def test_a_local_sweep_starts_its_own_ray_beside_a_running_one(tmp_path):
    """With another Ray instance on the machine, ``ray.init()`` would join it (and refuse the
    sweep's own settings); a local sweep starts an instance of its own."""
    ray_cli = Path(sys.executable).with_name("ray")
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--port=6411", "--num-cpus=1", "--block"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        time.sleep(8)  # the head is up and has written its address for ray.init() to find
        assert head.poll() is None
        marks = tmp_path / "marks"
        marks.mkdir()
        results = run_grid(grid(marks, xs=(0, 1)), tmp_path / "out", RAY)
        assert [results[f"x/{x}"]["square"] for x in (0, 1)] == [0, 1]
        assert not ray.is_initialized()  # the sweep's own instance is gone again
    finally:
        os.killpg(head.pid, signal.SIGTERM)  # --block: the head and its processes stop
        head.wait(timeout=60)
