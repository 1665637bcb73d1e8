"""Figure helpers of the benchmark studies: matplotlib without a display, atomic PNG files and
bars of a summary over seeds. matplotlib (the ``plots`` extra) is imported on first use."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from coachgan_envs.atomic import atomic_write


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display)."""
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError("benchmark figures need matplotlib: pip install coachgan[plots]") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, dpi: int) -> Path:
    """Write ``fig`` to ``path`` atomically (the format from its suffix) and close it."""
    with atomic_write(path) as f:
        fig.savefig(f, format=path.suffix.lstrip("."), dpi=dpi)
    pyplot().close(fig)
    return path


def mean_bars(
    ax: Any,
    summary: Mapping[str, Mapping[str, Any]],
    metric: str,
    labels: Sequence[str] | None = None,
    error_bars: bool = True,
    **bar_kwargs: Any,
) -> tuple[list[float], list[float]]:
    """One bar per model of ``summary`` (:func:`benchmarks.harness.aggregate`'s): ``metric``'s
    mean over the seeds, with its standard deviation as error bar and, with several seeds,
    each seed's value as a dot; ticks named ``labels`` (default the model names). Returns the
    means and the standard deviations."""
    names = list(summary)
    means = [summary[n][metric]["mean"] for n in names]
    stds = [summary[n][metric]["std"] for n in names]
    ax.bar(range(len(names)), means, yerr=stds if error_bars else None, **bar_kwargs)
    for i, name in enumerate(names):
        per_seed = summary[name][metric].get("per_seed", [])
        if error_bars and len(per_seed) > 1:
            ax.plot([i] * len(per_seed), per_seed, "k.", ms=4, zorder=3)
    ax.set_xticks(range(len(names)), names if labels is None else labels)
    return means, stds
