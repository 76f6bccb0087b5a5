"""The Makefile's %.mp4 rule: its ffmpeg command on frames from the render stage.

The command is read from the Makefile itself, so that the test follows the
rule; it runs only where ffmpeg and ffprobe are installed.
"""
from __future__ import annotations

import json
import pathlib
import re
import shutil
import subprocess

import pytest

from stages import render
from test_render import _write_inputs

ROOT = pathlib.Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(not (shutil.which("ffmpeg") and shutil.which("ffprobe")),
                                reason="ffmpeg and ffprobe not on PATH (apt-get install ffmpeg)")


def makefile_ffmpeg_command(stem: str) -> str:
    """The ffmpeg line of the Makefile's %.mp4 rule, for target STEM.mp4, as bash runs it."""
    text = (ROOT / "Makefile").read_text().replace("\\\n", " ")
    rule = re.search(r"^%\.mp4:.*\n((?:\t.*\n)+)", text, re.M)
    assert rule, "Makefile: no %.mp4 rule"
    lines = [line.strip().lstrip("@-+") for line in rule[1].splitlines()]
    commands = [line for line in lines if line.startswith("ffmpeg ")]
    assert len(commands) == 1, f"Makefile: the %.mp4 rule has {len(commands)} ffmpeg lines"
    fps = re.search(r"^FPS \?= *(\S+)", text, re.M)
    assert fps, "Makefile: no FPS ?= default"
    command = (commands[0].replace("$(FPS)", fps[1]).replace("$*", stem)
               .replace("$@", f"{stem}.mp4").replace("$$", "$"))
    assert "$" not in command, f"Makefile variable left in {command!r}"
    return command


@pytest.mark.parametrize("first, count, width, height", [(0, 6, 32, 24), (7, 3, 33, 25)])
def test_makefile_ffmpeg_command_makes_a_video_of_every_frame(tmp_path, first, count,
                                                              width, height):
    # A frame range that does not start at 0 and an odd size (padded to even for x264)
    dpath, ppath = _write_inputs(tmp_path)
    frames = tmp_path / "walk.frames"            # as the %.frames/.done rule writes them
    frames.mkdir()
    assert render.main([dpath, ppath, "-o", str(frames / "frame.%04d.png"), "--size",
                        f"{width}x{height}", "--frames", f"{first}:{first + count}", "-q"]) == 0
    assert len(list(frames.glob("frame.*.png"))) == count
    command = makefile_ffmpeg_command("walk")
    run = subprocess.run(["bash", "-eu", "-o", "pipefail", "-c", command], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, f"{command}: {run.stderr}"
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=codec_name,width,height,nb_read_frames",
                            "-of", "json", str(tmp_path / "walk.mp4")],
                           capture_output=True, text=True, timeout=60, check=True)
    stream, = json.loads(probe.stdout)["streams"]
    assert int(stream["nb_read_frames"]) == count
    assert (stream["width"], stream["height"]) == (width + width % 2, height + height % 2)
