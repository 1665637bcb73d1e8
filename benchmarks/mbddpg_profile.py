"""ModelBasedDDPG's cost against SB3's DDPG, side by side: seconds per env step and per gradient
step, for one or more checkouts of the code in the same run, and a profile of its updates.

Each measurement is a fresh process (torch on one thread) running the code of one checkout
(``--code LABEL=DIR``: ``PYTHONPATH=DIR``, e.g. a ``git worktree`` of an older commit; default:
this checkout, labelled ``now``), with that checkout's ``mbddpg_setup.make_model`` settings
(the env recipe's shared ones; ModelBasedDDPG's own are that checkout's defaults, or what its
recipe sets in older checkouts). A measurement: learn ``learning_starts`` + ``--settle`` steps
untimed (the models' warm-up updates included), then time ``--steps`` more env steps of
``learn`` (``seconds_per_step``), then one call of ``train`` making ``--updates`` gradient
steps on the filled buffer (``seconds_per_update``: one gradient step of the actor and critic,
with the model updates its settings make per gradient step).
DDPG is SB3's, the same in every checkout: it runs once per env and repeat, under the first
``--code``. Repeats interleave the checkouts, so that a change of the machine's load falls on
all of them.

Writes ``OUT/results.json``: ``{"command", "machine", "runs": [...], "summary": {env: {label:
{"seconds_per_step", "seconds_per_update", "step_ratio", "update_ratio"}}}}`` (medians over
repeats; ratios to DDPG's medians), and prints the table.

Before/after:  git worktree add /tmp/mb_before <commit>
               python -m benchmarks.mbddpg_profile --code before=/tmp/mb_before now=. \
                   --repeats 3 --out benchmarks/results/mbddpg_profile
Profile:       python -m benchmarks.mbddpg_profile --profile --envs Reacher-v5 --updates 2000
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

# As a worker this file runs as a script, with another checkout on the path: the driver's imports
# (this checkout's harness) come in ``main``.
ALGORITHMS = ("ModelBasedDDPG", "DDPG")


def measure(
    env_id: str,
    algo: str,
    seed: int,
    settle: int,
    steps: int,
    updates: int,
    mbddpg_kwargs: dict[str, Any],
) -> dict[str, float]:
    """Seconds per env step of ``learn`` and per gradient step of ``train`` (see the docstring)."""
    import time

    import torch

    from benchmarks.mbddpg_setup import make_model

    torch.set_num_threads(1)
    model = make_model(env_id, algo, seed, {}, mbddpg_kwargs)
    model.learn(model.learning_starts + settle)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    per_step = (time.perf_counter() - start) / steps
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=model.batch_size)
    per_update = (time.perf_counter() - start) / updates
    return {"seconds_per_step": per_step, "seconds_per_update": per_update}


def profile(env_id: str, updates: int, mbddpg_kwargs: dict[str, Any], top: int) -> None:
    """cProfile of ``updates`` gradient steps of ModelBasedDDPG, the ``top`` functions by their
    own time (this checkout's code)."""
    import cProfile
    import pstats

    import torch

    from benchmarks.mbddpg_setup import make_model

    torch.set_num_threads(1)
    model = make_model(env_id, "ModelBasedDDPG", 0, {}, mbddpg_kwargs)
    model.learn(model.learning_starts + 100)
    profiler = cProfile.Profile()
    profiler.runcall(model.train, gradient_steps=updates, batch_size=model.batch_size)
    pstats.Stats(profiler).sort_stats("tottime").print_stats(top)


def run_worker(code: Path, job: dict[str, Any]) -> dict[str, float]:
    """:func:`measure` in a fresh process running the checkout at ``code``."""
    env = {**os.environ, "PYTHONPATH": str(code.resolve()), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, __file__, "--worker", json.dumps(job)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def summarize(runs: list[dict[str, Any]], labels: list[str]) -> dict[str, Any]:
    """Per env, DDPG's and each checkout's medians over the repeats, with the ratios to DDPG."""
    summary: dict[str, Any] = {}
    for env_id in dict.fromkeys(r["env"] for r in runs):

        def median(label: str, key: str, env_id: str = env_id) -> float:
            return float(
                np.median([r[key] for r in runs if (r["env"], r["label"]) == (env_id, label)])
            )

        ddpg = {key: median("DDPG", key) for key in ("seconds_per_step", "seconds_per_update")}
        summary[env_id] = {"DDPG": ddpg}
        measured = {r["label"] for r in runs if r["env"] == env_id}
        # The rows measured so far (the file is rewritten after every run)
        for label in (label for label in labels if label in measured):
            row = {key: median(label, key) for key in ddpg}
            row["step_ratio"] = row["seconds_per_step"] / ddpg["seconds_per_step"]
            row["update_ratio"] = row["seconds_per_update"] / ddpg["seconds_per_update"]
            summary[env_id][label] = row
    return summary


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        print(json.dumps(measure(**json.loads(sys.argv[2]))))
        return
    from benchmarks.harness import (
        add_kwargs_option,
        command_line,
        machine,
        print_table,
        study_parser,
        write_json,
    )

    parser = study_parser(__doc__)
    parser.add_argument(
        "--code",
        nargs="+",
        default=["now=."],
        help="LABEL=DIR checkouts to time side by side (default: now=.)",
    )
    parser.add_argument("--envs", nargs="+", default=["Pendulum-v1", "Reacher-v5"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--settle", type=int, default=200, help="untimed steps after the warm-up")
    parser.add_argument("--steps", type=int, default=1000, help="timed env steps")
    parser.add_argument("--updates", type=int, default=500, help="timed gradient steps")
    parser.add_argument("--profile", action="store_true", help="only profile this checkout")
    parser.add_argument("--top", type=int, default=30, help="functions the profile prints")
    add_kwargs_option(
        parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings (every code)"
    )
    parser.add_argument("--out", type=Path, help="directory for results.json")
    args = parser.parse_args()

    if args.profile:
        for env_id in args.envs:
            profile(env_id, args.updates, args.mbddpg_kwargs, args.top)
        return
    codes = dict(item.split("=", 1) for item in args.code)
    labels = list(codes)
    runs: list[dict[str, Any]] = []
    for repeat in range(args.repeats):
        for env_id in args.envs:
            # DDPG is SB3's, the same under every checkout
            jobs = [("DDPG", "DDPG", codes[labels[0]])]
            jobs += [(label, "ModelBasedDDPG", codes[label]) for label in labels]
            for label, algo, code in jobs:
                job = dict(
                    env_id=env_id,
                    algo=algo,
                    seed=args.seed,
                    settle=args.settle,
                    steps=args.steps,
                    updates=args.updates,
                    mbddpg_kwargs=args.mbddpg_kwargs,
                )
                result = run_worker(Path(code), job)
                runs.append({"env": env_id, "label": label, "repeat": repeat, **result})
                print(
                    f"{env_id} {label} (repeat {repeat}): "
                    f"{1000 * result['seconds_per_step']:.2f} ms per env step, "
                    f"{1000 * result['seconds_per_update']:.2f} ms per gradient step",
                    flush=True,
                )
                if args.out:
                    summary = summarize(runs, labels)
                    payload = {
                        "command": command_line(),
                        "codes": codes,
                        "machine": machine(),
                        "runs": runs,
                        "summary": summary,
                    }
                    write_json(args.out / "results.json", payload)
    summary = summarize(runs, labels)
    print_table(
        [
            ("env", "<12"),
            ("code", "<16"),
            ("ms/env step", ">12.2f"),
            ("ms/grad step", ">13.2f"),
            ("step/DDPG", ">10"),
            ("grad/DDPG", ">10"),
        ],
        (
            (
                env_id,
                label,
                1000 * row["seconds_per_step"],
                1000 * row["seconds_per_update"],
                f"{row.get('step_ratio', 1.0):.2f}",
                f"{row.get('update_ratio', 1.0):.2f}",
            )
            for env_id, rows in summary.items()
            for label, row in rows.items()
        ),
    )
    print(f"(medians of {args.repeats} repeats; ratios to DDPG in the same run)")
    if args.out:
        print(f"wrote {args.out}/results.json")


if __name__ == "__main__":
    main()
