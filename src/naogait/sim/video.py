"""Headless MP4 of a simulation run, from the ``follow`` camera that tracks the robot.

Anything with a MuJoCo model and data (:class:`Scene`; :class:`naogait.sim.Simulation` is one)
can be rendered.

Rendering uses MuJoCo's offscreen renderer (``MUJOCO_GL=egl`` on machines without a display,
set by :mod:`naogait.sim` on import) with shadows and reflections off, about 20 ms a 640x480
frame here (``shared/notes/tooling.md``); frames stream to ``imageio``'s ffmpeg writer
(libx264), so a long run does not accumulate frames in memory.
"""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np

from naogait.errors import InvalidInput


class Scene(Protocol):
    """What rendering needs of a simulation.

    Attributes:
        mj_model: The MuJoCo model (cameras, offscreen buffer size).
        mj_data: The state to render.
    """

    mj_model: mujoco.MjModel
    mj_data: mujoco.MjData


@dataclass(frozen=True)
class VideoConfig:
    """Video settings.

    Attributes:
        fps: Frames per second of simulated time [1/s].
        width: Frame width [px].
        height: Frame height [px].
        camera: Model camera to render (``follow`` tracks the robot's CoM).
    """

    fps: int = 30
    width: int = 640
    height: int = 480
    camera: str = "follow"


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer, headless when there is no display.

    MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported. If it was
    imported before :mod:`naogait.sim` could default that to ``egl`` on a machine without a
    display, the default GLFW backend cannot open a context; then the EGL backend is used,
    which is what ``MUJOCO_GL=egl`` would have selected.
    """
    from mujoco.rendering.classic import gl_context

    backend = getattr(gl_context, "GLContext", None)
    if (platform.system() == "Linux" and not os.environ.get("DISPLAY") and backend is not None
            and getattr(backend, "__module__", "").startswith("mujoco.glfw")):
        from mujoco.egl import GLContext as EglContext

        gl_context.GLContext = EglContext
    return mujoco.Renderer(model, height=height, width=width)


def render_frame(sim: Scene, renderer: mujoco.Renderer, camera: str = "follow"
                 ) -> np.ndarray:
    """Render the current state of ``sim`` to an RGB array (height, width, 3), no shadows."""
    renderer.update_scene(sim.mj_data, camera=camera)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    return renderer.render()


class VideoRecorder:
    """Capture frames of a running simulation into an MP4 file.

    Args:
        sim: The simulation.
        path: Output ``.mp4`` path (parent directories are created).
        config: Frame rate, size and camera.

    Raises:
        InvalidInput: the camera does not exist or the size exceeds the model's offscreen
            buffer.
    """

    def __init__(self, sim: Scene, path: str | Path,
                 config: VideoConfig | None = None) -> None:
        import imageio.v2 as imageio

        self.config = config or VideoConfig()
        c = self.config
        m = sim.mj_model
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, c.camera) < 0:
            raise InvalidInput(f"video camera {c.camera!r} is not in the model")
        if c.width > m.vis.global_.offwidth or c.height > m.vis.global_.offheight:
            raise InvalidInput(f"video size {c.width}x{c.height} exceeds the offscreen buffer "
                               f"{m.vis.global_.offwidth}x{m.vis.global_.offheight}")
        self.sim = sim
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.renderer = make_renderer(m, c.width, c.height)
        self.writer = imageio.get_writer(self.path, fps=c.fps, codec="libx264",
                                         macro_block_size=8, quality=7)
        self.frames = 0
        self._next = 0.0
        self.capture()

    def capture(self) -> None:
        """Render and write one frame of the current state."""
        self.writer.append_data(render_frame(self.sim, self.renderer, self.config.camera))
        self.frames += 1
        self._next = self.frames / self.config.fps

    def maybe_capture(self, time: float) -> None:
        """Capture a frame if ``time`` [s] has reached the next frame time."""
        if time + 1e-9 >= self._next:
            self.capture()

    def close(self) -> None:
        """Finish the file and free the renderer."""
        self.writer.close()
        self.renderer.close()


def save_frame(sim: Scene, path: str | Path, width: int = 640, height: int = 480,
               camera: str = "follow") -> Path:
    """Render the current state of ``sim`` to a PNG file."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    renderer = make_renderer(sim.mj_model, width, height)
    try:
        imageio.imwrite(path, render_frame(sim, renderer, camera))
    finally:
        renderer.close()
    return path
