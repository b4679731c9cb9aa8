"""terrain-env video: an MP4 that lasts the simulated seconds, frame choice, bad input."""

from __future__ import annotations

import pytest

from terrain_env.experiments import video

pytest.importorskip("imageio_ffmpeg")


def test_rover_video_lasts_the_simulated_seconds(tmp_path) -> None:
    import imageio_ffmpeg

    out = tmp_path / "sub" / "rover.mp4"
    res = video.render_video("rover", "bai2019", "oracle", "scripted", 3, 1.0, out,
                             width=160, height=120)
    assert res["path"] == str(out) and res["seed"] == 3
    assert res["fps"] == pytest.approx(50.0) and res["frames"] == 50
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == res["frames"]
    assert secs == pytest.approx(1.0, abs=1 / res["fps"])
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    reader.close()
    assert meta["size"] == (160, 120) and meta["fps"] == pytest.approx(50.0)
    assert [p.name for p in out.parent.iterdir()] == ["rover.mp4"]  # no temporary left


@pytest.mark.parametrize("fps", [50.0, 25.0, 30.0])
def test_frames_sample_the_clock(fps) -> None:
    steps = video._frame_steps(2.0, fps, 0.02)
    assert len(steps) == round(2.0 * fps) and steps[0] == 0
    assert all(abs(s * 0.02 - k / fps) <= 0.01 + 1e-9 for k, s in enumerate(steps))


@pytest.mark.parametrize(("kw", "match"), [
    ({"robot": "drone"}, "unknown robot 'drone'"),
    ({"belief": "psychic"}, "unknown belief mode 'psychic'"),
    ({"belief": "none,oracle"}, "one mode"),
    ({"controller": "nope.zip"}, "'scripted' or a path"),
    ({"seconds": 0.0}, "seconds must be a positive"),
    ({"fps": -1.0}, "fps must be"),
    ({"width": 8}, "width and height"),
])
def test_bad_arguments_name_the_value(tmp_path, kw, match) -> None:
    args = {"robot": "rover", "layout": "bai2019", "belief": "oracle", "controller": "scripted",
            "seed": 0, "seconds": 1.0, "out": tmp_path / "x.mp4", **kw}
    with pytest.raises(ValueError, match=match):
        video.render_video(**args)
    assert not (tmp_path / "x.mp4").exists()
