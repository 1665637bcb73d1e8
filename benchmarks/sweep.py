"""A study's grid of independent runs, run in this process or as Ray tasks, nothing lost.

A study lists its runs (:class:`Run`: a name, a module-level function and its keyword
arguments) and calls :func:`run_grid`, which returns every run's result in the grid's order
however it ran:

- **serial** (``--serial``, or Ray not installed): one run after another in this process.
- **Ray** (the default where the ``ray`` extra is installed): each run a Ray task asking for
  one CPU, torch on one thread inside it. A local Ray instance on this machine's cores is
  started for the sweep (``--ray-cpus`` caps it), or ``--ray-address auto``/``HOST:PORT``
  joins a running cluster. A task whose worker process dies is retried (``--retries``).

With an output folder, every finished run is written as it finishes to
``OUT/runs/<name>.json`` (atomically: its keyword arguments, its result, where and how long it
ran), and the same command run again loads those and runs only the missing ones; a run file
made with other arguments is refused rather than mixed in. Ctrl-C stops the sweep (Ray tasks
cancelled) and keeps what finished.

A cluster of several machines: every node needs this repository at the same path with its
virtual environment (``bash scripts/setup.sh`` and ``pip install -e ".[ray]"``); start the head
with ``ray start --head --port 6379`` and each other node with ``ray start --address HEAD:6379``,
then run the study on the head with ``--ray-address auto``. The run results come back to the
command; files a run writes itself (the CoachGAN studies' per-seed models and figures) land on
the node that ran it, so give ``--out`` on a shared filesystem there.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import multiprocessing
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.harness import write_json

#: What a run file holds besides the result; a rerun compares ``kwargs``.
RUN_FILE_VERSION = 1


@dataclass(frozen=True)
class Run:
    """One run of a grid: ``fn(**kwargs)``, returning a JSON-able dict.

    ``name`` is unique within the grid and names the run's file (``/`` makes subfolders), e.g.
    ``"Pendulum-v1/DDPG/seed0"``; ``fn`` is a module-level function (Ray imports it by name in
    its workers); ``kwargs`` are JSON values, so that a rerun can tell the same run again.
    ``untracked`` are passed too but say how a run shows itself, not what it computes
    (progress bars): a kept run counts as the same run whatever they were.
    """

    name: str
    fn: Callable[..., dict[str, Any]]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    untracked: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name or self.name.startswith("/") or ".." in self.name.split("/"):
            raise ValueError(f"Run name must be a relative file name, got {self.name!r}")
        try:
            json.dumps(self.arguments)
        except (TypeError, ValueError) as err:
            raise ValueError(
                f"Run {self.name!r}: kwargs must be JSON values (numbers, strings, lists, dicts), "
                f"got {err}"
            ) from None

    @property
    def arguments(self) -> dict[str, Any]:
        """What ``fn`` is called with: ``kwargs`` and ``untracked``."""
        return {**self.kwargs, **self.untracked}


def ray_available() -> bool:
    return importlib.util.find_spec("ray") is not None


#: Set in the environment of the sweep's Ray workers: each run there has one CPU.
ONE_CPU_TASK_VARIABLE = "COACHGAN_SWEEP_ONE_CPU_TASK"


def in_one_cpu_task() -> bool:
    """Whether this process runs a sweep's Ray task, which has one CPU: a run that would use a
    second core beside itself (a worker process) does that work in its own process instead."""
    return os.environ.get(ONE_CPU_TASK_VARIABLE) == "1"


class InlineExecutor(Executor):
    """An executor that runs what is submitted at once, in this process (for one-CPU tasks)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # handed to the caller through future.result()
            future.set_exception(err)
        return future


def second_core() -> Executor:
    """Where a run puts the work that can go beside its own: a worker process (spawned, so it
    starts clean) on the second core, or this process when the run is a sweep's one-CPU task
    (:func:`in_one_cpu_task`), where what is submitted runs at once."""
    if in_one_cpu_task():
        return InlineExecutor()
    return ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))


def add_sweep_options(parser: argparse.ArgumentParser) -> None:
    """``--serial``, ``--ray-address``, ``--ray-cpus`` and ``--retries``."""
    group = parser.add_argument_group("sweep (how the grid of runs is run)")
    group.add_argument(
        "--serial",
        action="store_true",
        help="run the grid in this process, one run after another (the default without Ray)",
    )
    group.add_argument(
        "--ray-address",
        help="join a running Ray cluster ('auto' or HOST:PORT); default: start a local one",
    )
    group.add_argument(
        "--ray-cpus",
        type=int,
        help="CPUs of the local Ray instance, so runs at once (default: all of this machine's)",
    )
    group.add_argument(
        "--retries",
        type=int,
        default=3,
        help="times a run whose Ray worker died is started again (default 3)",
    )


@dataclass(frozen=True)
class SweepOptions:
    """How :func:`run_grid` runs a grid; :meth:`from_args` reads :func:`add_sweep_options`."""

    serial: bool = False
    ray_address: str | None = None
    ray_cpus: int | None = None
    retries: int = 3

    def __post_init__(self) -> None:
        if self.ray_cpus is not None and self.ray_cpus < 1:
            raise ValueError(f"ray_cpus must be >= 1, got {self.ray_cpus}")
        if self.retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}")
        if self.ray_address and self.ray_cpus:
            raise ValueError("ray_cpus sizes a local Ray instance: not with ray_address")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> SweepOptions:
        return cls(args.serial, args.ray_address, args.ray_cpus, args.retries)

    @property
    def uses_ray(self) -> bool:
        if self.serial:
            return False
        if not ray_available():
            if self.ray_address:
                raise SystemExit("--ray-address needs Ray: pip install -e '.[ray]'")
            return False
        return True


def run_grid(
    runs: Sequence[Run], out: Path | None, options: SweepOptions = SweepOptions()
) -> dict[str, dict[str, Any]]:
    """Every run's result, ``{name: result}`` in the order of ``runs``.

    Args:
        runs: The grid; names unique.
        out: The study's output folder: finished runs are kept in ``out/runs/`` and not run
            again. ``None``: nothing kept, every run runs.
        options: Serial or Ray, and Ray's settings.

    Raises:
        ValueError: Two runs share a name, or a kept run file has other kwargs.
        SystemExit: On Ctrl-C (exit status 130), after keeping what finished.
    """
    names = [run.name for run in runs]
    if len(set(names)) != len(names):
        raise ValueError(f"run names must be unique, got {names}")
    results = {run.name: _load_finished(run, out) for run in runs}
    todo = [run for run in runs if results[run.name] is None]
    # A single run gains nothing from Ray on this machine, and may use a second core itself
    mode = "Ray" if (len(todo) > 1 or options.ray_address) and options.uses_ray else "serial"
    print(
        f"sweep: {len(runs)} runs, {len(runs) - len(todo)} kept from earlier, {len(todo)} to run"
        + (f" ({mode})" if todo else ""),
        flush=True,
    )
    nodes: dict[str, int] = {}
    try:
        finished = _ray_runs(todo, options) if mode == "Ray" else _serial_runs(todo)
        for run, record in finished:
            if record["ray_node"]:
                nodes[record["ray_node"]] = nodes.get(record["ray_node"], 0) + 1
            # As a kept run reads back, so a result is the same however it ran
            record["result"] = as_json(record["result"], run.name)
            if out is not None:
                write_json(_run_file(out, run.name), record)
            results[run.name] = record["result"]
            print(f"sweep: {run.name} finished in {record['seconds']:.1f} s", flush=True)
    except KeyboardInterrupt:
        kept = sum(r is not None for r in results.values())
        where = f", kept in {out / 'runs'}; run the same command again for the rest" if out else ""
        print(f"\nsweep stopped: {kept} of {len(runs)} runs finished{where}", flush=True)
        raise SystemExit(130) from None
    if nodes:
        print(f"sweep: runs per Ray node {nodes}", flush=True)
    return results


def as_json(result: Any, name: str) -> Any:
    """``result`` as JSON reads it back: numpy scalars and arrays as numbers and lists, tuples
    as lists; anything else JSON cannot hold is an error naming the run."""

    def convert(value: Any) -> Any:
        if isinstance(value, np.generic | np.ndarray):
            return value.tolist()
        raise TypeError(f"run {name!r} returned {type(value).__name__} {value!r}, not JSON")

    return json.loads(json.dumps(result, default=convert))


def _run_file(out: Path, name: str) -> Path:
    return out / "runs" / f"{name}.json"


def _load_finished(run: Run, out: Path | None) -> dict[str, Any] | None:
    path = None if out is None else _run_file(out, run.name)
    if path is None or not path.exists():
        return None
    record = json.loads(path.read_text())
    if record.get("version") != RUN_FILE_VERSION:
        raise ValueError(f"{path} is not a run file of this version ({RUN_FILE_VERSION})")
    # Compared as JSON, as they were written (tuples become lists)
    if record.get("kwargs") != json.loads(json.dumps(run.kwargs)):
        raise ValueError(
            f"{path} holds run {run.name!r} with other arguments ({record.get('kwargs')}, now "
            f"{dict(run.kwargs)}): give another --out, or delete the file to run it again"
        )
    return record["result"]


def _record(run: Run, result: dict[str, Any], seconds: float, where: dict) -> dict[str, Any]:
    return {
        "version": RUN_FILE_VERSION,
        "name": run.name,
        "function": f"{run.fn.__module__}.{run.fn.__qualname__}",
        "kwargs": run.kwargs,
        "seconds": seconds,
        **where,
        "result": result,
    }


def execute(fn: Callable[..., dict[str, Any]], kwargs: Mapping[str, Any]) -> tuple[dict, float]:
    """``fn(**kwargs)`` on one torch thread (the runs share the cores), and its seconds."""
    if importlib.util.find_spec("torch") is not None:
        import torch

        torch.set_num_threads(1)
    start = time.perf_counter()
    result = fn(**kwargs)
    return result, time.perf_counter() - start


def _where() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid()}


def _serial_runs(todo: Sequence[Run]) -> Iterator[tuple[Run, dict[str, Any]]]:
    for run in todo:
        result, seconds = execute(run.fn, run.arguments)
        yield run, _record(run, result, seconds, {**_where(), "ray_node": None})


def _ray_task(fn: Callable[..., dict[str, Any]], kwargs: Mapping[str, Any]):
    import ray

    result, seconds = execute(fn, kwargs)
    return result, seconds, {**_where(), "ray_node": ray.get_runtime_context().get_node_id()}


def _ray_runs(todo: Sequence[Run], options: SweepOptions) -> Iterator[tuple[Run, dict]]:
    import ray

    # Workers import the runs' functions by module name: from this repository, on every node
    repo = str(Path(__file__).resolve().parent.parent)
    runtime_env = {
        "env_vars": {
            "PYTHONPATH": os.pathsep.join(p for p in (repo, os.environ.get("PYTHONPATH")) if p),
            "OMP_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
            ONE_CPU_TASK_VARIABLE: "1",
        }
    }
    started_here = not ray.is_initialized()
    if started_here:
        local = options.ray_address is None
        ray.init(
            # "local": a new instance of our own even where another runs on this machine
            # (without it, ray.init joins that one and refuses our settings)
            address="local" if local else options.ray_address,
            num_cpus=options.ray_cpus if local else None,
            include_dashboard=False,
            runtime_env=runtime_env,
            log_to_driver=True,
            # Ray runs its workers 15 nicer than itself: any other process on the machine
            # would then slow the runs. The runs are the work here.
            _system_config={"worker_niceness": 0} if local else None,
        )
    task = ray.remote(num_cpus=1, max_retries=options.retries)(_ray_task)
    pending = {task.remote(run.fn, run.arguments): run for run in todo}
    # Ctrl-C while Ray waits: noted by a handler of our own and raised between waits, where no
    # library code in between can take the KeyboardInterrupt
    interrupted = threading.Event()
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:  # signal handlers live there
        previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set())
    try:
        while pending:
            if interrupted.is_set():
                raise KeyboardInterrupt
            done, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            if not done:
                continue
            run = pending.pop(ref := done[0])
            result, seconds, where = ray.get(ref)
            yield run, _record(run, result, seconds, where)
    finally:
        if in_main_thread:  # None: a handler not set from Python, such as the default
            signal.signal(signal.SIGINT, previous or signal.default_int_handler)
        for ref in pending:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()
