"""``python -m gesjax.analysis video``: a committed checkpoint's episodes as a GIF."""

import numpy as np
import pytest
from PIL import Image

from gesjax import REPO_ROOT
from gesjax.analysis.__main__ import main
from gesjax.analysis.video import write_video
from gesjax.errors import UserError

RUN = REPO_ROOT / "checkpoints" / "kitchen" / "referencing"


@pytest.mark.slow
def test_video_of_two_episodes_has_one_frame_a_step(tmp_path, capsys):
    out = tmp_path / "ep.gif"
    assert main(["video", "--run-dir", str(RUN), "--episodes", "2", "--max-frames", "3",
                 "--out", str(out)]) == 0
    assert f"written: {out}" in capsys.readouterr().out
    gif = Image.open(out)
    assert gif.n_frames == 3
    # One row of four 1.6-inch panels per episode at 80 dpi.
    assert gif.size == (512, round((2 * 1.6 + 0.3) * 80))
    frames = []
    for i in range(gif.n_frames):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB"), np.int16))
    assert np.abs(frames[2] - frames[0]).max() > 0, "the frames never change"


def test_bad_outputs_are_refused_before_any_work(tmp_path):
    with pytest.raises(UserError, match=r"\.gif or \.mp4"):
        main(["video", "--run-dir", str(RUN), "--out", str(tmp_path / "ep.avi")])
    with pytest.raises(UserError, match="--episodes"):
        main(["video", "--run-dir", str(RUN), "--episodes", "0", "--out", str(tmp_path / "ep.gif")])


@pytest.mark.filterwarnings("ignore:os.fork")
def test_mp4_frames_are_written_or_the_extra_is_named(tmp_path):
    frames = [np.full((32, 48, 3), 40 * i, np.uint8) for i in range(4)]
    try:
        import imageio.v3 as iio
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        with pytest.raises(UserError, match=r'pip install "gesjax\[video\]"'):
            write_video(frames, tmp_path / "ep.mp4", fps=4)
        return
    path = write_video(frames, tmp_path / "ep.mp4", fps=4)
    read = iio.imread(path)
    assert read.shape == (4, 32, 48, 3)
    assert np.abs(read[..., 0].mean(axis=(1, 2)) - 40 * np.arange(4)).max() < 8
