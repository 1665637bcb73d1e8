"""What the benchmark studies share: timing, aggregation over seeds, the results file, the
printed table, the common command-line options and atomic JSON writes.

Torch-free, so the env benchmarks do not pay for it; figures are in :mod:`benchmarks.figures`,
the SB3 callbacks in :mod:`benchmarks.callbacks`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from coachgan_envs.atomic import atomic_write

R = TypeVar("R")

# --- timing and aggregation ---------------------------------------------------------------


def timed(fn: Callable[..., R], *args: Any, **kwargs: Any) -> tuple[R, float]:
    """``fn(*args, **kwargs)`` and the wall-clock seconds it took."""
    start = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - start


class StageClock:
    """Wall-clock seconds of the consecutive stages of a run, in the order they ran::

    clock = StageClock()
    with clock("expert"):
        ...
    clock.seconds  # {"expert": 12.3}
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            elapsed = time.perf_counter() - start
            self.seconds[stage] = self.seconds.get(stage, 0.0) + elapsed


def print_stage_times(stage_seconds: Sequence[Mapping[str, float]], total: float) -> None:
    """Where a study's wall-clock time went: each stage's seconds summed over the seeds (one
    :attr:`StageClock.seconds` per seed) and its share of ``total`` seconds, the rest as
    "other". Seeds run side by side (or kept from an earlier run) spend more seconds in their
    stages than ``total``: the shares are then of the stages' sum, and there is no rest."""
    stages: dict[str, float] = {}
    for seconds in stage_seconds:
        for stage, value in seconds.items():
            stages[stage] = stages.get(stage, 0.0) + value
    spent = sum(stages.values())
    if spent <= total:
        stages["other (start-up, worker process, files)"] = total - spent
        print(f"\nWhere the {total:.0f} s went:")
    else:
        print(
            f"\nWhere the time went: {spent:.0f} s in the stages, summed over the seeds, in "
            f"{total:.0f} s (they ran side by side, or were kept from an earlier run):"
        )
    width = max(len(stage) for stage in stages)
    print_table(
        [("stage", f"<{width}"), ("s", ">7.1f"), ("share", ">7.1%")],
        [(stage, value, value / max(total, spent)) for stage, value in stages.items()],
    )


def stats(values: Iterable[float]) -> dict[str, Any]:
    """Mean, (population) standard deviation and the values, one per seed."""
    arr = np.array(list(values), dtype=float)
    return {"mean": float(arr.mean()), "std": float(arr.std()), "per_seed": arr.tolist()}


def aggregate(
    per_seed: Sequence[Mapping[str, Any]],
    metrics: Sequence[str] | None = None,
    details: bool = False,
) -> dict[str, dict[str, Any]]:
    """The summary of a study over seeds, one entry per model.

    Args:
        per_seed: One dict per seed with ``"results"`` (``{model: {metric: value}}``) and
            ``"seconds"`` (``{model: training seconds}``, 0 for a model without an entry).
        metrics: The metrics to summarise; default every metric of a model.
        details: Also keep every seed's results of a model, under ``"details"``.

    Returns:
        ``{model: {metric: stats, "train_seconds": stats[, "details": [per seed]]}}``.
    """
    summary = {}
    for name, first in per_seed[0]["results"].items():
        row = {
            key: stats(seed["results"][name][key] for seed in per_seed)
            for key in (metrics or first)
        }
        row["train_seconds"] = stats(seed["seconds"].get(name, 0.0) for seed in per_seed)
        if details:
            row["details"] = [seed["results"][name] for seed in per_seed]
        summary[name] = row
    return summary


# --- the results file ---------------------------------------------------------------------


def command_line() -> str:
    """The command that runs this benchmark again: ``python -m benchmarks.<name> <args>``."""
    module = sys.modules["__main__"].__spec__.name
    return shlex.join(["python", "-m", module, *sys.argv[1:]])


def args_record(args: argparse.Namespace) -> dict[str, Any]:
    """The parsed arguments as JSON values (paths as strings)."""
    return {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}


def machine(**extra: Any) -> dict[str, Any]:
    """Where the numbers were measured; the CPUs are shared, so the load at the end too."""
    return {
        "python": platform.python_version(),
        "processor": platform.processor(),
        "load_average_1_5_15_min_at_end": list(os.getloadavg()),
        **extra,
    }


def study_payload(
    settings: Mapping[str, Any],
    summary: Mapping[str, Any],
    per_seed: Sequence[Mapping[str, Any]],
    **machine_extra: Any,
) -> dict[str, Any]:
    """The results file of a study over seeds: its command, ``settings``, the machine, the
    ``summary`` (:func:`aggregate`'s, plus anything else summed over the seeds) and every
    seed's own results under ``"per_seed"``."""
    return {
        "command": command_line(),
        **settings,
        "machine": machine(**machine_extra),
        **summary,
        "per_seed": list(per_seed),
    }


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically (what JSON cannot hold, such as a
    class in a settings dict, as its ``str``)."""
    with atomic_write(path) as f:
        f.write(json.dumps(data, indent=2, default=str).encode())
    return path


# --- the printed table --------------------------------------------------------------------

_ALIGN_AND_WIDTH = re.compile(r"[<>^]?\d*")


def print_table(columns: Sequence[tuple[str, str]], rows: Iterable[Sequence[Any]]) -> None:
    """Print a header line and one line per row.

    Args:
        columns: ``(header, format spec)`` per column, e.g. ``("model", "<26")`` or
            ``("s/step", ">9.4f")``; the header takes the spec's alignment and width. A cell
            that may be text (``"n/a"``) is passed formatted, under a spec without a type.
        rows: The cells of each line.
    """
    header = [format(h, _ALIGN_AND_WIDTH.match(spec)[0]) for h, spec in columns]
    print(" ".join(header))
    for row in rows:
        print(" ".join(format(cell, spec) for cell, (_, spec) in zip(row, columns, strict=True)))


def print_model_table(summary: Mapping[str, Mapping[str, Any]], metric: str) -> None:
    """The studies' table: per model, ``metric``'s mean ± std over the seeds, the ratio of its
    mean to the expert's and the mean training seconds."""
    expert = summary["expert"][metric]["mean"]
    print()
    print_table(
        [("model", "<26"), (metric, ">13"), ("vs expert", ">10.2f"), ("train s", ">9.1f")],
        (
            (
                name,
                f"{row[metric]['mean']:.3f}±{row[metric]['std']:.3f}",
                row[metric]["mean"] / expert,
                row["train_seconds"]["mean"],
            )
            for name, row in summary.items()
        ),
    )


# --- command-line options -----------------------------------------------------------------


def study_parser(doc: str) -> argparse.ArgumentParser:
    """A parser described by the first line of the script's docstring ``doc``."""
    return argparse.ArgumentParser(description=doc.splitlines()[0])


def add_out(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--out DIR``, the folder for the results: ``default``, required where there is none."""
    parser.add_argument(
        "--out",
        type=Path,
        default=None if default is None else Path(default),
        required=default is None,
        help="folder for the results",
    )


def add_seed(parser: argparse.ArgumentParser) -> None:
    """``--seed N`` (default 0)."""
    parser.add_argument("--seed", type=int, default=0)


def add_seed_count(parser: argparse.ArgumentParser, default: int | None, help: str) -> None:
    """``--seeds N`` seeds from ``--first-seed K`` (default 0): seeds K .. K+N-1."""
    parser.add_argument("--seeds", type=int, default=default, help=help)
    parser.add_argument(
        "--first-seed", type=int, default=0, help="the first seed (default 0): K .. K+N-1"
    )


def add_preset(parser: argparse.ArgumentParser, presets: Mapping[str, Any], default: str) -> None:
    """``--preset NAME``, one of ``presets``."""
    parser.add_argument("--preset", choices=sorted(presets), default=default)


#: The preset fields that the CoachGAN studies' command lines override, and what each one is.
TEACHER_STUDENT_OVERRIDES = {
    "teacher_members": "number of teacher starts",
    "teacher_steps": "steps of each teacher start",
    "student_steps": "steps of each trained student",
}


def add_preset_overrides(parser: argparse.ArgumentParser, fields: Mapping[str, str]) -> None:
    """``--FIELD N`` (its dashes for the underscores) for each preset field of ``fields``
    (``{field: what it is}``), read back by :func:`preset_overrides`."""
    for field, what in fields.items():
        flag = "--" + field.replace("_", "-")
        parser.add_argument(flag, type=int, help=f"override the preset's {what}")


def preset_overrides(
    parser: argparse.ArgumentParser, args: argparse.Namespace, fields: Mapping[str, str]
) -> dict[str, int]:
    """The fields of ``fields`` given on the command line, for ``dataclasses.replace``; a value
    below 1 is a usage error naming its flag."""
    given = {field: getattr(args, field) for field in fields if getattr(args, field) is not None}
    for field, value in given.items():
        if value < 1:
            parser.error(f"--{field.replace('_', '-')} must be >= 1, got {value}")
    return given


def add_expert_from(parser: argparse.ArgumentParser, what: str) -> None:
    """``--expert-from RUN``: take ``what`` of each seed from RUN, an earlier run's ``--out``."""
    parser.add_argument(
        "--expert-from",
        type=Path,
        metavar="RUN",
        help=f"take {what} of each seed from RUN, the --out folder of an earlier run of this "
        "study, instead of training the expert",
    )


def checked_expert_from(
    parser: argparse.ArgumentParser,
    run: Path | None,
    seeds: Iterable[int],
    problems: Callable[[Path, int], Sequence[Any]],
) -> str | None:
    """``--expert-from``'s folder ``run`` made absolute, or ``None`` where it was not given; a
    usage error listing, for every seed, what ``problems(run, seed)`` finds wrong (missing
    files, settings that differ) before anything trains."""
    if run is None:
        return None
    found = [problem for seed in seeds for problem in problems(run, seed)]
    if found:
        parser.error(
            f"--expert-from {run} lacks what the seeds need: " + ", ".join(map(str, found))
        )
    return str(run.resolve())


def add_kwargs_option(parser: argparse.ArgumentParser, flag: str, help: str) -> None:
    """``flag`` taking a JSON object of keyword arguments (default ``{}``)."""
    parser.add_argument(flag, type=json.loads, default={}, help=help)
