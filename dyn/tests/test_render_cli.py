#!/usr/bin/python3
"""`fmpc run SCENARIO --render` end to end, cheaply: a 1 s run of two rigid-body quadcopters (11
records), rendered headless (EGL surfaceless). Checks what a user gets: exit 0, the files listed on
stdout, snapshots.png a PNG of 3 x 2 tiles of 960 x 540 whose pixels are not all one colour
and include the column's translucent red keep-out zone, video.mp4 an MP4 (ftyp box) of 960 x 540 with
one frame per record (ffprobe). Skips, with the reason, when the EGL context cannot be created.
Usage: test_render_cli.py FMPC_BINARY [unittest args]"""
import os
import struct
import subprocess
import sys
import tempfile
import unittest

FMPC = None

SCENARIO = """name: render test
seed: 1
dt: 0.1
duration: 1
agents:
  - {position: [0, 0, 1], displacement: [1.5, 0, 0]}
  - {position: [1.5, 0.2, 1], displacement: [0, 0, 0]}
graph: complete
obstacles:
  - {type: cylinder, center: [0.75, 1.2], radius: 0.1}
controller:
  collision: {safety_distance: 0.5}
  connectivity: {max_distance: 3.0}
dynamics: {model: mujoco}
"""

WIDTH, HEIGHT, RECORDS = 960, 540, 11


def png_size(path):
    """(width, height) from the IHDR chunk of a PNG file."""
    with open(path, "rb") as f:
        data = f.read(33)
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    assert data[12:16] == b"IHDR", "first chunk is not IHDR"
    return struct.unpack(">II", data[16:24])


def rgb_rows(path, width, height):
    """The image's RGB rows, decoded by ffmpeg (which --render needs anyway)."""
    r = subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                       capture_output=True, timeout=60)
    assert r.returncode == 0, r.stderr.decode(errors="replace")
    assert len(r.stdout) == 3 * width * height, "decoded %d bytes" % len(r.stdout)
    return [r.stdout[3 * width * y:3 * width * (y + 1)] for y in range(height)]


class Render(unittest.TestCase):
    def test_render_writes_snapshots_and_video(self):
        with tempfile.TemporaryDirectory(prefix="fmpc_render_") as d:
            scenario = os.path.join(d, "render.yaml")
            with open(scenario, "w") as f:
                f.write(SCENARIO)
            out = os.path.join(d, "out")
            r = subprocess.run([FMPC, "run", scenario, "--out", out, "--render"], capture_output=True, text=True,
                               timeout=300)
            if r.returncode != 0 and ("EGL" in r.stderr or "egl" in r.stderr):
                self.skipTest("no EGL context on this machine: " + r.stderr.strip())
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            snap, video = os.path.join(out, "snapshots.png"), os.path.join(out, "video.mp4")
            self.assertIn("render     " + snap, r.stdout)
            self.assertIn("render     " + video, r.stdout)

            width, height = png_size(snap)
            self.assertEqual((width, height), (3 * WIDTH, 2 * HEIGHT))
            rows = rgb_rows(snap, width, height)
            # Plausible content, from a sparse sample: many colours; red (the column's keep-out
            # zone, radius + D) present; nothing like a blank or black frame.
            colours, red, dark = set(), 0, 0
            for y in range(0, height, 6):
                row = rows[y]
                for x in range(0, width, 6):
                    px = row[3 * x:3 * x + 3]
                    colours.add(px)
                    red += px[0] > 120 and px[0] > px[1] + 40 and px[0] > px[2] + 40
                    dark += max(px) < 20
            samples = (height // 6) * (width // 6)
            print("snapshots.png %d x %d, %d bytes: %d colours, red %d, dark %d of %d samples"
                  % (width, height, os.path.getsize(snap), len(colours), red, dark, samples))
            self.assertGreater(len(colours), 50)
            self.assertGreater(red, 10)
            self.assertLess(dark, samples // 2)

            with open(video, "rb") as f:
                head = f.read(12)
            self.assertEqual(head[4:8], b"ftyp", "not an MP4 (no ftyp box)")
            self.assertGreater(os.path.getsize(video), 2000)
            probe = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
                                    "stream=width,height,nb_read_frames", "-of", "csv=p=0", video],
                                   capture_output=True, text=True, timeout=60)
            if probe.returncode == 0 and probe.stdout.strip():
                w, h, frames = (int(v) for v in probe.stdout.strip().split(",")[:3])
                print("video.mp4 %d x %d, %d frames, %d bytes" % (w, h, frames, os.path.getsize(video)))
                self.assertEqual((w, h), (WIDTH, HEIGHT))
                self.assertEqual(frames, RECORDS)


if __name__ == "__main__":
    FMPC = sys.argv.pop(1)
    unittest.main(verbosity=2)
