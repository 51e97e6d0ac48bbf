"""Writing animation frames to MP4 (ffmpeg from imageio-ffmpeg) and GIF (imageio), used by
:func:`modworm.plot.animate` (docs/plots.md, "Animation")."""

from __future__ import annotations

import subprocess
import tempfile
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import numpy as np


def _ffmpeg_available() -> bool:
    """Whether imageio-ffmpeg can find an ffmpeg binary."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # ImportError, RuntimeError: no binary for this platform
        return False
    return True


#: H.264 constant rate factor: 20 is visually lossless for these line drawings (it is
#: what imageio-ffmpeg's ``quality=6`` maps to).
_CRF = 20


def _write_mp4(tmp: Path, frames: Iterator[np.ndarray], fps: float, size_px) -> None:
    """Pipe raw RGB frames into ffmpeg (the binary shipped with imageio-ffmpeg).

    ffmpeg is started here rather than through ``imageio_ffmpeg.write_frames``: that
    function passes ``preexec_fn=os.setpgrp`` to :class:`subprocess.Popen` (to keep
    Ctrl-C away from ffmpeg). With a ``preexec_fn`` CPython must ``fork()`` the whole,
    multithreaded process and run Python code in the child, which is what JAX warns
    about ("os.fork() was called … JAX is multithreaded"). ``process_group=0`` gives
    ffmpeg its own process group in the child without Python code, so CPython can
    spawn it with ``vfork``/``posix_spawn`` and no fork handlers run.
    """
    import imageio_ffmpeg

    w, h = int(size_px[0]), int(size_px[1])
    rate = Fraction(fps).limit_denominator(1_000_000)
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-y",
        "-v",
        "error",
        "-f",
        "rawvideo",
        "-vcodec",
        "rawvideo",
        "-s",
        f"{w}x{h}",
        "-pix_fmt",
        "rgb24",
        "-r",
        str(rate),
        "-i",
        "-",
        "-an",
        "-vcodec",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        str(_CRF),
        # the temporary file ends in .part: name the container explicitly
        "-f",
        "mp4",
        "-movflags",
        "+faststart",
        str(tmp),
    ]
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log, process_group=0
        )
        try:
            for frame in frames:
                proc.stdin.write(memoryview(np.ascontiguousarray(frame, dtype=np.uint8)))
        except BrokenPipeError:
            pass  # ffmpeg stopped early: its exit status and message are reported below
        except BaseException:
            # an error while rendering, or Ctrl-C (ffmpeg is in its own process group and
            # does not see it): stop ffmpeg, the partial file is discarded by atomic_path
            proc.kill()
            proc.wait()
            raise
        finally:
            try:
                proc.stdin.close()
            except BrokenPipeError:
                pass
        code = proc.wait()
        if code != 0:
            log.seek(0)
            message = log.read().decode(errors="replace").strip()[-2000:]
            raise RuntimeError(
                f"ffmpeg failed (exit status {code}) writing the video: "
                f"{message or 'no message'}. Command: {' '.join(cmd)}"
            )


def _write_gif(tmp: Path, frames: Iterator[np.ndarray], fps: float) -> None:
    from PIL import Image

    def paletted() -> Iterator[Image.Image]:
        for frame in frames:
            yield Image.fromarray(frame).quantize(256, method=Image.Quantize.FASTOCTREE)

    images = paletted()
    first = next(images)
    with open(tmp, "wb") as fh:  # our handle: closed even when a frame fails
        first.save(
            fh,
            format="GIF",
            save_all=True,
            append_images=images,
            duration=max(10, int(round(1000.0 / fps))),
            loop=0,
            optimize=False,
        )
