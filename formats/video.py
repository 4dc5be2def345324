"""Camera streams as MP4 with PyAV: one episode's frames in, frames of a time range out.

Frame i of a stream written here has the timestamp i / fps [s] exactly (time base 1/fps), as LeRobot's reader
expects. The codecs are lossy: docs/lerobot.md gives the error round-tripped frames meet.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np

from hypergoal.formats.keys import FormatError

#: frames of the decode that may sit this far [s] from their nominal time i / fps and still count as frame i
TIMESTAMP_TOLERANCE_S = 1e-4


@dataclass(frozen=True)
class VideoSettings:
    """How camera frames are encoded: ``codec`` (an FFmpeg encoder PyAV ships, e.g. libsvtav1 or libx264),
    ``crf`` (constant rate factor: lower keeps more detail), ``gop`` (frames between key frames: small keeps
    random access cheap), ``pix_fmt`` (yuv420p halves the colour resolution)."""

    codec: str = "libsvtav1"
    crf: int = 30
    gop: int = 2
    pix_fmt: str = "yuv420p"

    def __post_init__(self) -> None:
        try:
            av.codec.Codec(self.codec, "w")
        except Exception as err:  # PyAV raises its own UnknownCodecError / ValueError by version
            raise FormatError(f"video codec {self.codec!r} is not an encoder this PyAV build has ({err}); use "
                              f"libsvtav1 or libx264.") from err
        if not isinstance(self.crf, int) or not 0 <= self.crf <= 63:
            raise FormatError(f"video crf must be a whole number in [0, 63], got {self.crf!r}.")
        if not isinstance(self.gop, int) or self.gop < 1:
            raise FormatError(f"video gop must be a positive whole number, got {self.gop!r}.")


def encode_video(path: Path, frames: np.ndarray, fps: int, settings: VideoSettings) -> None:
    """Write ``frames`` (T, H, W, 3) uint8 RGB, H and W even, to a new MP4 at ``path``."""
    height, width = frames.shape[1:3]
    if height % 2 or width % 2:
        raise FormatError(f"camera frames are {height}x{width} px; {settings.pix_fmt} video needs an even height "
                          f"and width, so crop the images by one pixel first.")
    path.parent.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints a banner per stream on stderr unless told errors only
    options = {"crf": str(settings.crf), "g": str(settings.gop)}
    with av.open(str(path), "w") as container:
        stream = container.add_stream(settings.codec, rate=fps, options=options)
        stream.width, stream.height, stream.pix_fmt = width, height, settings.pix_fmt
        for rgb in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")))
        container.mux(stream.encode(None))


def probe_video(path: Path) -> dict:
    """codec, pix_fmt, height, width of the first video stream of ``path``."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        ctx = stream.codec_context
        return {"codec": stream.codec.canonical_name, "pix_fmt": ctx.pix_fmt, "height": ctx.height,
                "width": ctx.width}


def decode_segment(path: Path, from_s: float, num_frames: int, fps: float) -> np.ndarray:
    """Frames (num_frames, H, W, 3) uint8 RGB of ``path`` whose times are ``from_s + i / fps`` [s]."""
    out: np.ndarray | None = None
    found = np.zeros(num_frames, dtype=bool)
    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            if from_s > 0:
                container.seek(int(from_s / stream.time_base), stream=stream, backward=True, any_frame=False)
            for frame in container.decode(stream):
                offset_s = float(frame.pts * frame.time_base) - from_s
                index = round(offset_s * fps)
                if index >= num_frames:
                    break
                if index < 0 or abs(offset_s - index / fps) > TIMESTAMP_TOLERANCE_S:
                    continue
                rgb = frame.to_ndarray(format="rgb24")
                if out is None:
                    out = np.empty((num_frames, *rgb.shape), dtype=np.uint8)
                out[index], found[index] = rgb, True
    except (av.error.FFmpegError, OSError) as err:
        raise FormatError(f"cannot decode video {path} ({err}); the dataset is damaged, fetch it again.") from err
    if out is None or not found.all():
        missing = int((~found).sum())
        raise FormatError(f"video {path} lacks {missing} of the {num_frames} frames from {from_s:.3f} s at {fps} "
                          f"fps that its episode lists; the dataset is damaged or its timestamps are off.")
    return out
