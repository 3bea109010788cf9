"""A trial from a bag as a video: the scenes of ``view.scene`` drawn with matplotlib, in the live view's
colours and labels, written as MP4 (imageio with imageio-ffmpeg's ffmpeg) or GIF (Pillow).

One frame every ``speed / fps`` sim seconds from the trial's start to its end, so a trial of T sim
seconds gives ``floor(T * fps / speed) + 1`` frames; the file is written atomically (``atomic_write``).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from social_foraging.atomic_write import atomic_file
from social_foraging.errors import InputError
from social_foraging.view.bag_source import BagTimeline, frame_times
from social_foraging.view.palette import (BACKGROUND, ENTITY_COLORS, FIELD_COLOR, HOME_COLOR, NO_ROLE_COLOR, PARKING_COLOR,
                                         ROLE_COLORS, STOPPED_COLOR, TEXT_COLOR)
from social_foraging.view.scene import Scene, SceneLayout

FORMATS = (".mp4", ".gif")
DEFAULT_FPS = 10.0
DEFAULT_WIDTH = 640               # px; a multiple of 16, as H.264 encoders want
MACRO_BLOCK = 16
DPI = 100
VIEW_MARGIN = 1.2                 # m around the field: room for the trial clock above it
GIF_COLORS = 48                   # the scene has a dozen colours; the rest is anti-aliasing


def check_video_options(path: Path, speed: float, fps: float = DEFAULT_FPS, width: int = DEFAULT_WIDTH) -> None:
    """InputError (one line) for a file type other than MP4 or GIF, a missing directory, a bad speed or width."""
    if path.suffix.lower() not in FORMATS:
        raise InputError("command line", "--video", f"{path}: must end in .mp4 or .gif")
    if not path.parent.is_dir():
        raise InputError("command line", "--video", f"{path.parent}: no such directory")
    if not (speed > 0 and np.isfinite(speed)):
        raise InputError("command line", "--speed", f"must be a positive number, got {speed}")
    if not (isinstance(width, int) and width >= MACRO_BLOCK and width % MACRO_BLOCK == 0):
        raise InputError("command line", "--video-width", f"must be a multiple of {MACRO_BLOCK} px, got {width}")
    if not (fps > 0 and np.isfinite(fps)):
        raise InputError("command line", "--fps", f"must be a positive number, got {fps}")


def frame_size(layout: SceneLayout, width: int = DEFAULT_WIDTH) -> tuple[int, int]:
    """(width, height) in px of a frame: the field's aspect, both multiples of 16."""
    x0, x1, y0, y1 = layout.bounds(margin=VIEW_MARGIN)
    height = round(width * (y1 - y0) / (x1 - x0) / MACRO_BLOCK) * MACRO_BLOCK
    return width, max(MACRO_BLOCK, height)


class _Canvas:
    """One matplotlib figure of the frame's size, redrawn per scene."""

    def __init__(self, layout: SceneLayout, size: tuple[int, int]) -> None:
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        self.size = size
        self.figure = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI, facecolor=BACKGROUND)
        FigureCanvasAgg(self.figure)
        self.axes = self.figure.add_axes((0, 0, 1, 1))
        self.layout = layout

    def draw(self, scene: Scene) -> np.ndarray:
        """The scene as an RGB array of the frame's size."""
        from matplotlib.patches import Circle, FancyArrow
        ax = self.axes
        ax.clear()
        ax.set_facecolor(BACKGROUND)
        x0, x1, y0, y1 = self.layout.bounds(margin=VIEW_MARGIN)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="datalim")
        ax.axis("off")
        points_per_m = self.size[0] / (x1 - x0) * 72.0 / DPI
        for item in scene.items:
            for disc in item.discs:
                ax.add_patch(Circle((disc.x, disc.y), disc.radius, color=disc.color, zorder=2 + disc.z))
            for line in item.lines:
                self._line(line, points_per_m)
            for arrow in item.arrows:
                dx, dy = np.cos(arrow.yaw) * arrow.length, np.sin(arrow.yaw) * arrow.length
                ax.add_patch(FancyArrow(arrow.x, arrow.y, dx, dy, width=0.03, head_width=0.12, head_length=0.1,
                                        length_includes_head=True, color=arrow.color, zorder=4))
            for label in item.labels:
                ax.text(label.x, label.y, label.text, color=label.color, fontsize=max(5.0, label.size * points_per_m),
                        ha="center" if item.group == "robots" else "left", va="bottom", zorder=5, linespacing=1.0)
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[:, :, :3].copy()

    def _line(self, line, points_per_m: float) -> None:
        points = list(line.points) + ([line.points[0]] if line.closed else [])
        width = max(0.6, line.width * points_per_m)
        if line.pairs:
            for a, b in zip(points[::2], points[1::2]):
                self.axes.plot((a[0], b[0]), (a[1], b[1]), color=line.color, lw=width, zorder=1.5)
        else:
            xs, ys = zip(*points)
            self.axes.plot(xs, ys, color=line.color, lw=width, zorder=1)


def _write_mp4(frames, out, fps: float) -> None:
    """H.264 by imageio-ffmpeg's ffmpeg, which writes to a path: into a scratch directory, then ``out``."""
    import imageio.v2 as imageio
    with tempfile.TemporaryDirectory(prefix="social_foraging_video_") as scratch:
        encoded = Path(scratch) / "video.mp4"
        with imageio.get_writer(encoded, format="FFMPEG", fps=fps, codec="libx264", pixelformat="yuv420p",
                                macro_block_size=MACRO_BLOCK, ffmpeg_log_level="error") as writer:
            for frame in frames:
                writer.append_data(frame)
        with open(encoded, "rb") as source:
            shutil.copyfileobj(source, out)


def _swatches(width: int, height: int = 32) -> np.ndarray:
    """A strip with a block of each of the scene's colours, as drawn (blended over the background)."""
    colors = [*ROLE_COLORS.values(), *ENTITY_COLORS.values(), NO_ROLE_COLOR, STOPPED_COLOR, HOME_COLOR, FIELD_COLOR,
              PARKING_COLOR, TEXT_COLOR]
    back = np.array(BACKGROUND[:3])
    rgb = [np.array(c[:3]) * c[3] + back * (1 - c[3]) for c in colors]
    block = max(1, width // len(rgb))
    strip = np.repeat(np.array([np.round(255 * c) for c in rgb], dtype=np.uint8), block, axis=0)
    strip = np.vstack([strip, np.tile(np.round(255 * back).astype(np.uint8), (width - len(strip), 1))])
    return np.repeat(strip[np.newaxis], height, axis=0)


def _write_gif(frames, out, fps: float) -> None:
    from PIL import Image
    # One palette for the whole film: unchanged pixels keep their index from frame to frame, so Pillow
    # stores each frame as the rectangle that changed. It is the first frame's with every colour of the
    # scene's palette beside it, so a colour that appears later (a sweeper, a carried entity) is in it.
    palette = None
    images = []
    for frame in frames:
        image = Image.fromarray(frame)
        if palette is None:
            palette = Image.fromarray(np.vstack([frame, _swatches(frame.shape[1])])).quantize(
                colors=GIF_COLORS, method=Image.Quantize.MEDIANCUT)
        images.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=True, disposal=1)


def write_video(timeline: BagTimeline, path: Path, trial: int = 0, speed: float = 5.0, fps: float = DEFAULT_FPS,
                width: int = DEFAULT_WIDTH, progress: bool = True) -> int:
    """Render trial ``trial`` of the bag into ``path`` (.mp4 or .gif) at ``speed`` sim s per video s;
    the number of frames written."""
    from tqdm import tqdm
    check_video_options(path, speed, fps, width)
    window = timeline.trial(trial)
    if window.end is None:
        raise InputError(str(timeline.contents.path), "--trial", f"trial {trial} has no END in the bag (cut short)")
    times = frame_times(window, speed, fps)
    canvas = _Canvas(timeline.layout, frame_size(timeline.layout, width))
    scenes = tqdm(timeline.fold(times), total=len(times), desc="video", unit="frame", disable=not progress)
    frames = (canvas.draw(scene) for scene in scenes)
    with atomic_file(path, field="--video") as out:
        (_write_mp4 if path.suffix.lower() == ".mp4" else _write_gif)(frames, out, fps)
    return len(times)
