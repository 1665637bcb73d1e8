"""Build the side virtual environment in which :mod:`benchmarks.mbddpg_demonstrations` runs
GAIL, from the ``imitation`` package.

imitation 1.0.1 pins ``gymnasium~=0.29`` and ``stable-baselines3~=2.2.1``, older than this
package's (gymnasium 1.x, SB3 2.4+), so it cannot share ``.venv``. This script makes its own venv
(default ``.venv-imitation`` in the repository root, ignored by git) with ``python -m venv`` and
installs, in this order:

1. the CPU build of torch (:data:`TORCH`: imitation asks for ``torch>=1.4.0`` and SB3 2.2.1 for
   ``torch>=1.13``, so the main venv's 2.13.0 fits), first, because with no torch installed the
   plain ``torch`` requirement of SB3 would pull a multi-GB CUDA build (as ``scripts/setup.sh``
   does for ``.venv``);
2. :data:`REQUIREMENTS`: imitation with its ``mujoco`` extra (gymnasium 0.29's MuJoCo envs, for
   Reacher), numpy below 2 (gymnasium 0.29 uses ``np.bool8``, gone in numpy 2) and MuJoCo below
   3.12, the main venv's bound.

The worker that runs there, :mod:`benchmarks.gail_worker`, imports only what that venv has
(numpy, gymnasium 0.29, SB3 2.2.1, imitation), never this package. Running the script again
on an existing venv installs what is missing and leaves the rest.

Command:    python -m benchmarks.imitation_venv [--path DIR]
Then:       python -m benchmarks.mbddpg_demonstrations ... (finds the venv at the same path;
            ``--imitation-venv DIR`` for another)
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

#: The repository root, where the default venv lies.
ROOT = Path(__file__).resolve().parent.parent
DEFAULT_PATH = ROOT / ".venv-imitation"
#: Installed first, on its own (see the module docstring).
TORCH = "torch==2.13.0"
#: Where the CPU build of torch lies, for a machine whose package index only has CUDA builds.
TORCH_CPU_INDEX = "https://download.pytorch.org/whl/cpu"
REQUIREMENTS = ("imitation[mujoco]==1.0.1", "numpy<2", "mujoco>=3.2,<3.12")
#: The command that builds the default venv, for error messages.
BUILD_COMMAND = "python -m benchmarks.imitation_venv"
#: What the built venv must import, and the checks that it is the venv GAIL needs.
CHECK = (
    "import gymnasium, imitation, stable_baselines3, torch; "
    "gymnasium.make('Reacher-v4').reset(seed=0); gymnasium.make('Pendulum-v1'); "
    "print('imitation', imitation.__version__, '| stable-baselines3', "
    "stable_baselines3.__version__, '| gymnasium', gymnasium.__version__, '| torch', "
    "torch.__version__)"
)


def venv_python(path: Path = DEFAULT_PATH) -> Path:
    """The python of the side venv at ``path``.

    Raises:
        FileNotFoundError: where there is none, naming the command that builds it.
    """
    python = Path(path) / "bin" / "python"
    if not python.exists():
        where = "" if Path(path).resolve() == DEFAULT_PATH else f" --path {path}"
        raise FileNotFoundError(
            f"GAIL runs in the side virtual environment {path}, which does not exist (no "
            f"{python}): build it with `{BUILD_COMMAND}{where}` from the repository root, or "
            "leave GAIL out with --methods ModelBasedDDPG"
        )
    return python


def build(path: Path = DEFAULT_PATH) -> str:
    """Make (or complete) the venv at ``path``; returns the versions it holds (:data:`CHECK`)."""
    path = Path(path)
    if not (path / "bin" / "python").exists():
        subprocess.run([sys.executable, "-m", "venv", str(path)], check=True)
    python = str(venv_python(path))
    pip = [python, "-m", "pip", "--disable-pip-version-check", "-q", "install"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True)
    has_torch = subprocess.run([python, "-c", "import torch"], capture_output=True).returncode == 0
    if not has_torch and subprocess.run([*pip, TORCH]).returncode != 0:
        subprocess.run([*pip, TORCH, "--index-url", TORCH_CPU_INDEX], check=True)
    subprocess.run([*pip, *REQUIREMENTS], check=True)
    versions = subprocess.run([python, "-c", CHECK], check=True, capture_output=True, text=True)
    return versions.stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--path",
        type=Path,
        default=DEFAULT_PATH,
        help=f"the venv's folder (default {DEFAULT_PATH})",
    )
    args = parser.parse_args()
    print(f"{args.path}: {build(args.path)}")


if __name__ == "__main__":
    main()
