"""The `reel` Python module (issue 12 §3): inspect, render with a progress callback while the GIL
is free, submit into a watch folder, and the CLI's error classes as exceptions.

Run by the e2e test `python_module::pytest_suite_passes` after `pipeline/python/build.sh`."""

import json
import os
import pathlib
import threading
import time

import OpenEXR
import pytest

import reel

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEMO = ROOT / "pipeline" / "demo" / "shot.usda"


def tiny_shot(dir, frames=2):
    text = (DEMO.read_text()
            .replace("endTimeCode = 24", f"endTimeCode = {frames}")
            .replace("int2 resolution = (320, 180)", "int2 resolution = (16, 9)")
            .replace("int reel:samples = 16", "int reel:samples = 1"))
    path = dir / "shot.usda"
    path.write_text(text)
    return path


def test_inspect_returns_the_cli_report():
    report = reel.inspect(str(DEMO), frames="1:3")
    assert report["camera"]["path"] == "/World/Camera"
    assert report["frames"] == [1.0, 2.0, 3.0]
    assert report["stats"]["triangles_rendered"] > 0


def test_render_reports_progress_and_writes_whole_frames(tmp_path):
    shot = tiny_shot(tmp_path, frames=3)
    events = []
    out = reel.render(str(shot), output=str(tmp_path / "out" / "r.####.exr"), samples=1,
                      aovs=["albedo"], progress=events.append)
    assert [pathlib.Path(p).name for p in out["written"]] == ["r.0001.exr", "r.0002.exr", "r.0003.exr"]
    percents = [e["percent"] for e in events]
    assert percents == sorted(percents) and percents[-1] == 100.0
    assert events[-1]["phase"] == "done" and events[-1]["frames_done"] == 3
    rendering = [e for e in events if e["phase"] == "rendering"]
    # The frame in flight (the multi-frame pass renders a window at once: its first frame).
    assert all(e["frame"] in (1.0, 2.0, 3.0) for e in rendering)
    assert [e["frames_done"] for e in rendering][-1] == 3
    f = OpenEXR.File(out["written"][1])
    assert "albedo" in f.parts[0].channels and float(f.parts[0].header["frame"]) == 2.0


def test_render_releases_the_gil(tmp_path):
    shot = tiny_shot(tmp_path, frames=4)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=count)
    t.start()
    start = time.monotonic()
    reel.render(str(shot), output=str(tmp_path / "g.####.exr"), resolution=(64, 36), samples=4)
    elapsed = time.monotonic() - start
    done.set()
    t.join()
    during = [x for x in ticks if start < x < start + elapsed]
    # A thread holding the GIL for the whole render would have let this one tick at most a
    # few times (at callbacks); free, it ticks every ~5 ms.
    assert len(during) > 0.3 * elapsed / 0.005, (len(during), elapsed)


def test_errors_raise_the_cli_classes_with_its_messages(tmp_path):
    broken = tmp_path / "broken.usda"
    broken.write_text('#usda 1.0\n def Xform "A" {{{')
    with pytest.raises(reel.InputError) as e:
        reel.render(str(broken), output=str(tmp_path / "x.exr"))
    assert "broken.usda" in str(e.value) and e.value.exit_code == 3
    assert isinstance(e.value, reel.ReelError)
    with pytest.raises(reel.UsageError, match="--samples 0"):
        reel.render(str(tiny_shot(tmp_path)), output=str(tmp_path / "y.####.exr"), samples=0)
    with pytest.raises(reel.UsageError, match="would all go to one file"):
        reel.render(str(tiny_shot(tmp_path)), output=str(tmp_path / "one.exr"))
    with pytest.raises(reel.UsageError, match="integrator"):
        reel.render(str(DEMO), output=str(tmp_path / "z.exr"), integrator="mlt")


def test_a_raising_callback_stops_the_render_and_propagates(tmp_path):
    shot = tiny_shot(tmp_path, frames=6)

    def stop(event):
        if event["frames_done"] >= 1:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        reel.render(str(shot), output=str(tmp_path / "s" / "c.####.exr"), progress=stop)
    written = sorted(p.name for p in (tmp_path / "s").iterdir())
    assert 1 <= len(written) < 6 and all(n.endswith(".exr") and not n.startswith(".") for n in written)


def test_submit_drops_a_shot_folder_atomically_with_a_safe_name(tmp_path):
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    shot = tiny_shot(tmp_path)
    where = pathlib.Path(reel.submit(str(inbox), str(shot), name="../../etc/x.usda", frames="1:2",
                                     samples=2, aovs=["Z"]))
    assert where.parent == inbox and where.name == "etc_x.usda"
    job = json.loads((where / "shot.json").read_text())
    assert job["shot"] == str(shot) and job["frames"] == "1:2"
    assert job["settings"]["samples"] == 2 and job["aovs"] == ["Z"]
    # Nothing but the finished folder in the inbox (no staging left behind).
    assert sorted(p.name for p in inbox.iterdir()) == ["etc_x.usda"]
    second = pathlib.Path(reel.submit(str(inbox), str(shot), name="../../etc/x.usda"))
    assert second.name == "etc_x.usda_1"
    with pytest.raises(reel.InputError):
        reel.submit(str(inbox), str(tmp_path / "nope.usda"))
