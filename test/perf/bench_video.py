"""Cost of ``cp-walking simulate --video``: the paper walk (6.5 s of sim time) with the
extended law, rendered at 30 fps, 640x480 (MuJoCo offscreen, EGL) and encoded to H.264.

Usage: .venv/bin/python test/perf/bench_video.py [--fps 30] [--size 640x480] [--out F.mp4]
       [--still F.png]
Prints the frames, the seconds of the walk, of rendering (scene, GL, read-back), of
encoding (feeding ffmpeg and waiting for it) and the total of the video; the target is a
video total under 60 s on the 2-core development machine. ``--still`` also writes the frame
at t = 2.5 s as a PNG (the image of resource/docs/video.md). Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from cp_walking.app.evaluation import video  # first: it picks MuJoCo's GL backend
from cp_walking.app.runner import run_walk
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fps", type=float, default=video.DEFAULT_FPS)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--out", help="keep the video here (default: a temporary file)")
    ap.add_argument("--still", help="write the frame at t = 2.5 s to this PNG")
    args = ap.parse_args()
    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    t0 = time.perf_counter()
    rec = video.QposRecorder(args.fps)
    res = run_walk(plan, "extended", frame_hook=rec)
    walk_s = time.perf_counter() - t0
    track = video.track_from_log(res.log, rec.ticks, rec.qpos, plan,
                                 video.law_label("extended"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / "walk.mp4"
        stats = video.render_video(rec.model, track,
                                   video.VideoOptions(out, args.fps, video.parse_size(args.size)),
                                   progress=None)
        if args.still:
            import imageio_ffmpeg
            import matplotlib.image
            import numpy as np

            w, h = video.parse_size(args.size)
            k = int(round(2.5 * args.fps))
            for i, raw in enumerate(imageio_ffmpeg.read_frames(str(out))):
                if i == k + 1:  # the first item is the metadata
                    matplotlib.image.imsave(args.still,
                                            np.frombuffer(raw, np.uint8).reshape(h, w, 3))
                    break
    print(f"walk: {res.log.n / 1000:.2f} s simulated in {walk_s:.1f} s")
    print(f"frames: {stats.frames} ({args.fps:g} fps, {args.size})")
    print(f"render seconds: {stats.render_s:.1f} ({1e3 * stats.render_s / stats.frames:.0f} ms "
          "per frame)")
    print(f"encode seconds: {stats.encode_s:.1f}")
    print(f"total: {stats.total_s:.1f} s (target < 60 s)")
    return 0 if stats.total_s < 60.0 else 1


if __name__ == "__main__":
    sys.exit(main())
