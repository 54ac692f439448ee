"""Make the pictures in docs/paper-scenario.md from a run of the paper's scenario.

    stewart simulate paper --out runs/paper --no-plots --quiet
    python docs/img/make_images.py runs/paper

writes ``docs/img/paper-animation-frame.png`` (a frame of ``stewart animate`` during the push)
and, where the Rerun viewer can render (a GPU, or Mesa's lavapipe: ``apt-get install
mesa-vulkan-drivers``), ``docs/img/paper-rerun.png`` (the viewer, headless, at the same time).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from PIL import Image

from stewart.view import load_motion, save_rrd
from stewart.view.animate import frames

HERE = Path(__file__).resolve().parent
AT_S = 7.0
"""The moment shown: during the paper's push (100 N along x, -50 N along z, 6 s to 8 s)."""


def animation_frame(run: Path) -> Path:
    """Write the animation's frame nearest ``AT_S`` as a small PNG (a 64-colour palette)."""
    motion, _ = load_motion(run)
    fps, count = 15.0, 240
    images = list(frames(motion, fps, count))
    k = int(round(AT_S / float(motion.time[-1]) * (len(images) - 1)))
    out = HERE / "paper-animation-frame.png"
    Image.fromarray(images[k]).quantize(colors=64).save(out, optimize=True)
    return out


def rerun_screenshot(run: Path) -> Path:
    """Write the Rerun viewer (headless, software rendering) at ``AT_S`` as a PNG."""
    import rerun as rr

    out = HERE / "paper-rerun.png"
    with tempfile.TemporaryDirectory() as tmp:
        rrd = save_rrd(run, Path(tmp) / "paper.rrd")
        viewer = rr.Viewer.spawn(
            headless=True,
            hide_welcome_screen=True,
            extra_args=["--renderer", "vulkan", "--window-size", "1280x720"],
        )
        try:
            viewer.open(str(rrd))
            time.sleep(5.0)  # let the recording load
            viewer.set_time("time", duration=AT_S, play_state="paused")
            time.sleep(3.0)
            raw = Path(tmp) / "shot.png"
            viewer.save_screenshot(str(raw))
            time.sleep(1.0)
        finally:
            viewer.quit()
        image = Image.open(raw).convert("RGB")
        image.thumbnail((1280, 720))
        image.quantize(colors=128).save(out, optimize=True)
    return out


if __name__ == "__main__":
    source = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/paper")
    print(animation_frame(source))
    if "--no-rerun" not in sys.argv:
        print(rerun_screenshot(source))
