"""Animated GIFs of gaits in closed-loop physics (``crawler crawl --gif``).

Frames come from a camera that tracks the chain's centre of mass (``mjCAMERA_TRACKING`` on
the root body, from above and behind), so the whole robot stays in frame wherever it crawls;
rendered offscreen by ``mujoco.Renderer`` (headless with ``MUJOCO_GL=egl`` or ``osmesa``).
The GIF plays at ``speedup`` times real time.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from crawler_env.common.io import atomic_path
from crawler_env.model import physics


def check_rendering() -> None:
    """Render one tiny frame offscreen, so that a command asked for GIFs fails before its run
    rather than after it.

    Raises:
        OSError: MuJoCo cannot make an OpenGL context here (one line, naming the fix).
    """
    try:
        renderer = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
    except Exception as exc:  # mujoco.FatalError, or the GL library's own error
        raise OSError(
            f"cannot render the GIFs here ({str(exc).splitlines()[0]}): set MUJOCO_GL=egl "
            "(or osmesa) on a machine without a display"
        ) from None
    renderer.close()


def chase_camera(model: mujoco.MjModel) -> mujoco.MjvCamera:
    """The camera of ``render()``: tracking the centre of mass of the chain
    (``physics.tracking_camera_config``)."""
    return physics.camera_from_config(physics.tracking_camera_config(model))


class FrameGrabber:
    """A ``rollout`` step hook keeping one frame every ``speedup / fps`` of simulated time
    (until ``until_s`` of simulated time, when given)."""

    def __init__(
        self,
        fps: float = 12.0,
        speedup: float = 2.0,
        width: int = 400,
        height: int = 300,
        until_s: float | None = None,
    ) -> None:
        self.fps, self.speedup = float(fps), float(speedup)
        self.until_s = until_s
        self.width, self.height = int(width), int(height)
        self.frames: list[np.ndarray] = []
        self._next_s = 0.0
        self._renderer: mujoco.Renderer | None = None
        self._camera: mujoco.MjvCamera | None = None

    def __call__(self, env, obs, action, info) -> None:
        u = env.unwrapped
        t = float(u.time_s)
        if t + 1e-9 < self._next_s or (self.until_s is not None and t > self.until_s + 1e-9):
            return
        if self._renderer is None:
            self._renderer = mujoco.Renderer(u.model, self.height, self.width)
            self._camera = chase_camera(u.model)
        self._renderer.update_scene(u.data, camera=self._camera)
        self.frames.append(self._renderer.render().copy())
        self._next_s += self.speedup / self.fps

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> FrameGrabber:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def save(self, path: str | Path) -> Path:
        """Write the frames as a looping GIF (one shared palette)."""
        from PIL import Image

        if not self.frames:
            raise ValueError("no frames to write: the run rendered nothing")
        images = [Image.fromarray(f) for f in self.frames]
        palette = images[len(images) // 2].quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        quantized = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
        with atomic_path(path) as tmp:
            quantized[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=quantized[1:],
                duration=round(1000 / self.fps),
                loop=0,
                optimize=True,
            )
        return Path(path)
