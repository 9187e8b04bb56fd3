"""Watching a `wbc.sim.mujoco_backend.MujocoRobot`: MP4 recording offscreen
(`VideoRecorder`) and MuJoCo's interactive viewer (`launch_viewer`)."""

from __future__ import annotations

import os
import sys

if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco

from wbc.sim.scene import OFFSCREEN_MAX, SimulationError


def _has_display() -> bool:
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def _ensure_offscreen_gl() -> None:
    """Without a display, make MuJoCo's Renderer use EGL even if mujoco was imported before
    this module set MUJOCO_GL (its GL backend is chosen at import time)."""
    if _has_display() or os.environ.get("MUJOCO_GL", "egl").lower() not in ("egl", ""):
        return
    try:
        from mujoco.rendering.classic import gl_context

        if getattr(gl_context.GLContext, "__module__", "").startswith("mujoco.egl"):
            return
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext
    except (ImportError, RuntimeError, AttributeError):  # leave it; Renderer will say why
        pass


class VideoRecorder:
    """Record a `MujocoRobot` at ``fps`` frames per simulated second: call `capture` every step.

    Writes an H.264 MP4 with imageio + imageio-ffmpeg (dependencies of wbc; SimulationError
    naming what to install when they are missing). A context manager; `close` finishes the file.
    """

    def __init__(
        self,
        sim: Any,
        path: str | Path,
        fps: int = 30,
        width: int = 640,
        height: int = 480,
        camera: str | int = "track",
    ) -> None:
        if not (isinstance(fps, int | float) and 0 < fps <= 1000):
            raise SimulationError(f"fps must be in (0, 1000], got {fps!r}")
        if not (0 < width <= OFFSCREEN_MAX[0] and 0 < height <= OFFSCREEN_MAX[1]):
            raise SimulationError(f"frame size must be at most {OFFSCREEN_MAX[0]}x{OFFSCREEN_MAX[1]} px")
        if width % 2 or height % 2:
            raise SimulationError("frame width and height must be even (H.264 needs it)")
        self.sim = sim
        self.path = Path(path)
        self.fps = float(fps)
        self.camera = camera
        _ensure_offscreen_gl()
        try:
            self._renderer = mujoco.Renderer(sim.model, height=height, width=width)
        except Exception as exc:
            raise SimulationError(
                f"cannot create a MuJoCo renderer ({exc}); without a display set MUJOCO_GL=egl "
                "before importing mujoco (wbc.sim.mujoco_backend does when DISPLAY is unset)"
            ) from None
        try:
            self._writer = _mp4_writer(self.path, self.fps)
        except SimulationError:
            self._renderer.close()
            raise
        self.output = self.path
        self.frames = 0
        self._next_t = sim.time
        self._closed = False

    def capture(self, force: bool = False) -> bool:
        """Render a frame if one is due (or ``force``); True when a frame was written."""
        if self._closed:
            raise SimulationError("this VideoRecorder is closed")
        if not force and self.sim.time < self._next_t - 1e-9:
            return False
        self._writer.append_data(self.sim.render(self._renderer, self.camera))
        self.frames += 1
        self._next_t += 1.0 / self.fps
        return True

    def close(self) -> Path:
        """Finish the video; returns its path."""
        if not self._closed:
            self._closed = True
            self._writer.close()
            self._renderer.close()
        return self.output

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def check_video_path(path: str | Path) -> None:
    """Raise SimulationError (one line: what is wrong, what to install) unless an MP4 can be
    written at ``path``: it ends in ``.mp4``, and imageio and imageio-ffmpeg with its ffmpeg
    binary are there. Cheap: call it before a long run."""
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise SimulationError(f"the video file must end in .mp4, got {path}")
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        raise SimulationError(
            f"writing {path.name} needs imageio and imageio-ffmpeg ({_one_line(exc)}): "
            "pip install imageio imageio-ffmpeg"
        ) from None


def _mp4_writer(path: Path, fps: float) -> Any:
    """An imageio writer of an H.264 MP4 at ``path``; SimulationError (one line) when it
    cannot write one."""
    check_video_path(path)
    import imageio.v2 as imageio

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb"):
            pass
        return imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=2)
    except (OSError, ValueError, RuntimeError) as exc:
        raise SimulationError(f"cannot write the video {path}: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def check_display() -> None:
    """Raise SimulationError (one line, naming what to do instead) when there is no display for
    the interactive viewer."""
    if not _has_display():
        raise SimulationError(
            "no display (DISPLAY/WAYLAND_DISPLAY unset): the viewer needs one; record a video "
            "instead: wbc run ... --video FILE.mp4"
        )


def launch_viewer(sim: Any) -> Any:
    """Open MuJoCo's passive viewer on ``sim``; returns its handle.

    Use: ``with launch_viewer(sim) as v: while v.is_running(): sim.step(); v.sync()``.
    Raises SimulationError without a display (`check_display`).
    """
    check_display()
    import mujoco.viewer

    return mujoco.viewer.launch_passive(sim.model, sim.data)
