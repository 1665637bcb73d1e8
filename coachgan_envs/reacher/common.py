"""What the MuJoCo reachers share: their renderer and its lifetime (the checks every env
shares are in :mod:`coachgan_envs.env_checks`)."""

from __future__ import annotations

import atexit
import contextlib
import importlib
import os
import sys
import threading
import weakref
from typing import Any

import mujoco
import numpy as np


def set_mujoco_state(model: mujoco.MjModel, data: mujoco.MjData, qpos: Any, qvel: Any) -> None:
    """Set ``data``'s ``qpos`` and ``qvel`` (checked: the model's sizes, finite), then recompute
    the kinematics (``mj_forward``), as gymnasium's ``MujocoEnv.set_state``."""
    qpos = np.asarray(qpos, dtype=np.float64)
    qvel = np.asarray(qvel, dtype=np.float64)
    if qpos.shape != (model.nq,) or qvel.shape != (model.nv,):
        raise ValueError(
            f"qpos and qvel must have shapes {(model.nq,)} and {(model.nv,)}, "
            f"got {qpos.shape} and {qvel.shape}"
        )
    if not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))):
        raise ValueError("qpos and qvel must be finite")
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(model, data)


def has_display() -> bool:
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def make_renderer(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    render_mode: str,
    width: int,
    height: int,
    camera: dict[str, Any],
    camera_name: str | None = None,
):
    """Gymnasium's ``MujocoRenderer`` for an env, made to work on a headless machine.

    Gymnasium reads ``MUJOCO_GL`` when it opens its OpenGL context; left unset with no display
    it settles on GLFW, which fails. We pick OSMesa, the software renderer the set-up script
    installs (set ``MUJOCO_GL`` yourself, e.g. to ``egl`` on a GPU machine, to override). With
    no display, ``"human"`` raises instead of letting GLFW abort the process.
    """
    if not has_display():
        if render_mode == "human":
            raise RuntimeError(
                'render_mode="human" needs a display (DISPLAY or WAYLAND_DISPLAY is unset); '
                'use render_mode="rgb_array" on a headless machine'
            )
        os.environ.setdefault("MUJOCO_GL", "osmesa")
    if os.environ.get("MUJOCO_GL") in ("osmesa", "egl"):
        _import_in_own_thread(f"mujoco.{os.environ['MUJOCO_GL']}")
    # Imported here: it pulls in an OpenGL binding the envs do not need otherwise.
    from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

    return MujocoRenderer(model, data, camera, width=width, height=height, camera_name=camera_name)


def _import_in_own_thread(module: str) -> None:
    """Import ``module`` (MuJoCo's PyOpenGL backend) from a thread of its own.

    PyOpenGL 4 keeps the ImportError of its optional accelerator, traceback and all, so the
    frames that first import it live as long as the process. Were they gymnasium's first
    ``OffScreenViewer`` (and the env rendering), that viewer would outlive the modules it needs
    and print "Exception ignored in: OffScreenViewer.__del__" at exit, closed or not. A
    thread's frames hold nothing of ours.
    """
    if module in sys.modules:
        return

    def target() -> None:
        # A failure shows where the viewer imports the backend itself, in the caller's thread.
        with contextlib.suppress(Exception):
            importlib.import_module(module)

    thread = threading.Thread(target=target, name=f"import {module}")
    thread.start()
    thread.join()


#: Envs with an open renderer, closed at interpreter exit if nobody did (see MujocoRendering).
_open_renderers: weakref.WeakSet[MujocoRendering] = weakref.WeakSet()


@atexit.register
def _close_open_renderers() -> None:
    # At exit, before the interpreter tears modules down: the renderers' own __del__ would run
    # after and fail to free their contexts with the OpenGL modules already gone.
    for env in list(_open_renderers):
        env.close()


class MujocoRendering:
    """The renderer of a MuJoCo reacher, for envs with ``model``, ``data``, ``render_mode``,
    ``width`` and ``height``: opened by the first :meth:`_render`, freed by :meth:`close`.

    An env nobody closes frees its renderer when it is garbage collected, or at interpreter
    exit (an ``atexit`` hook closes every env whose renderer is still open).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    render_mode: str | None
    width: int
    height: int
    _renderer: Any = None

    def _render(self, camera: dict[str, Any], camera_name: str | None = None) -> Any:
        """Render a frame in ``render_mode``, opening the renderer with the free ``camera``
        (gymnasium's ``default_cam_config``) or the model's ``camera_name`` if not open."""
        if self._renderer is None:
            self._renderer = make_renderer(
                self.model,
                self.data,
                self.render_mode,
                self.width,
                self.height,
                camera,
                camera_name=camera_name,
            )
            _open_renderers.add(self)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        """Free the renderer and its OpenGL context (a later render opens a new one); calling
        it again, or without a renderer, does nothing."""
        _open_renderers.discard(self)
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
