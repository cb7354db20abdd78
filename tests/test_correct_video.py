"""``python -m harness correct`` on videos, folders and globs of images.

The sequence path corrects every frame with the map of the first one: its
frames must equal the single-image path's frames bit for bit, keep the
frame count and the frame rate, and a damaged input must end in one line
and exit code 2 with what was written still readable.
"""
import cv2
import numpy as np
import pytest

from core import lens as L
from correction import maps
from harness.cli import main

FPS = 12.5
N = 7


def _frames(n=N, size=(160, 120), seed=0):
    rng = np.random.default_rng(seed)
    return [cv2.GaussianBlur(rng.integers(0, 256, (size[1], size[0], 3), dtype=np.uint8), (0, 0), 1.5)
            for _ in range(n)]


def _write_video(path, frames, fourcc, fps=FPS):
    h, w = frames[0].shape[:2]
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    assert wr.isOpened()
    for f in frames:
        wr.write(f)
    wr.release()


def _read_video(path):
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    fps = cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    return out, fps


@pytest.fixture
def clip(tmp_path):
    """A 7-frame MJPG video of a 160x120 fisheye, its lens, and its frames as decoded (PNG on disk)."""
    L.save(L.preset("equisolid", (160, 120)), tmp_path / "lens.json")
    _write_video(tmp_path / "in.avi", _frames(), "MJPG")
    decoded, fps = _read_video(tmp_path / "in.avi")
    assert len(decoded) == N and fps == FPS
    (tmp_path / "dec").mkdir()
    for i, f in enumerate(decoded):
        cv2.imwrite(str(tmp_path / "dec" / f"f{i}.png"), f)
    return tmp_path


def _run(capsys, *argv):
    try:
        rc = main(["correct", *map(str, argv)])
    except SystemExit as e:
        rc = e.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


VIEW = ("--view", "equirect", "--scale", "0.4")     # shrinking: prefilter samples blurred copies


@pytest.mark.parametrize("interp", ["prefilter", "bilinear", "mipmap"])
def test_video_frames_equal_single_image_frames(clip, capsys, interp):
    d = clip
    rc, so, _ = _run(capsys, d / "in.avi", "--model", d / "lens.json", *VIEW, "--interp", interp,
                     "--out", d / "seq_%03d.png")
    assert rc == 0 and f"wrote {N} frames" in so
    for i in range(N):
        rc, _, _ = _run(capsys, d / "dec" / f"f{i}.png", "--model", d / "lens.json", *VIEW, "--interp", interp,
                        "--out", d / "one.png")
        assert rc == 0
        one = cv2.imread(str(d / "one.png"), cv2.IMREAD_UNCHANGED)
        seq = cv2.imread(str(d / f"seq_{i:03d}.png"), cv2.IMREAD_UNCHANGED)
        assert one.shape == seq.shape and np.array_equal(one, seq), i


def test_video_out_keeps_count_rate_and_frames(clip, capsys):
    """Lossless FFV1 (.mkv): the decoded output is the numbered-image output, frame for frame."""
    d = clip
    common = (d / "in.avi", "--model", d / "lens.json", *VIEW, "--interp", "prefilter")
    assert _run(capsys, *common, "--out", d / "out.mkv")[0] == 0
    assert _run(capsys, *common, "--out", d / "png_%02d.png")[0] == 0
    got, fps = _read_video(d / "out.mkv")
    assert len(got) == N and fps == FPS
    for i, f in enumerate(got):
        png = cv2.imread(str(d / f"png_{i:02d}.png"))
        h, w = png.shape[:2]
        assert f.shape == (h + h % 2, w + w % 2, 3)            # codecs keep even sides: padded with the fill
        assert np.array_equal(f[:h, :w], png) and np.all(f[h:] == 0) and np.all(f[:, w:] == 0), i
    # mp4v: lossy, but count and rate kept; --fps overrides the rate
    assert _run(capsys, *common, "--out", d / "out.mp4", "--fps", 30)[0] == 0
    got, fps = _read_video(d / "out.mp4")
    assert len(got) == N and fps == 30.0 and got[0].shape == f.shape


def test_frames_every_folder_glob(clip, capsys):
    d = clip
    rc, so, _ = _run(capsys, d / "in.avi", "--model", d / "lens.json", "--frames", "1:6", "--every", 2,
                     "--out", d / "sel")
    assert rc == 0 and "wrote 3 frames" in so
    assert sorted(p.name for p in (d / "sel").iterdir()) == ["frame_000001.png", "frame_000003.png",
                                                             "frame_000005.png"]
    # a folder and a glob of the decoded frames give the same images as the video (natural order: f2 < f10)
    rc, so, _ = _run(capsys, d / "dec", "--model", d / "lens.json", "--frames", "1:6", "--every", 2,
                     "--out", d / "fold_%d.png")
    assert rc == 0 and "wrote 3 frames" in so
    for i in (1, 3, 5):
        assert np.array_equal(cv2.imread(str(d / f"fold_{i}.png")), cv2.imread(str(d / "sel" / f"frame_{i:06d}.png")))
    rc, so, _ = _run(capsys, d / "dec" / "f*.png", "--model", d / "lens.json", "--out", d / "g.avi")
    assert rc == 0 and f"wrote {N} frames to" in so and "25 fps" in so     # images have no rate: 25
    assert len(_read_video(d / "g.avi")[0]) == N


def test_truncated_video_one_line_exit_2_output_valid(clip, capsys):
    d = clip
    data = (d / "in.avi").read_bytes()
    (d / "cut.avi").write_bytes(data[:len(data) * 6 // 10])
    rc, _, err = _run(capsys, d / "cut.avi", "--model", d / "lens.json", "--out", d / "cut_out.mkv")
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "truncated or damaged" in err, err
    got, fps = _read_video(d / "cut_out.mkv")          # closed properly: it plays up to the failing frame
    decodable = len(_read_video(d / "cut.avi")[0])
    assert 0 < len(got) == decodable < N and fps == FPS


@pytest.mark.parametrize("argv,needle", [
    (["--out", "{d}/o.png"], "one image"),
    (["--out", "{d}/o.xyz"], "numbered images"),
    (["--out", "{d}/in.avi/o.mkv"], "is not a folder"),
    (["--size", "100000", "--out", "{d}/o.mkv"], "32767"),
    (["--view", "cubemap", "--out", "{d}/o.mkv"], "one --face"),
    (["--frames", "20:30", "--out", "{d}/o.mkv"], "no frames"),
    (["--frames", "3:2", "--out", "{d}/o.mkv"], "A < B"),
    (["--every", "0", "--out", "{d}/o.mkv"], "positive"),
])
def test_bad_sequence_input_one_line_exit_2(clip, capsys, argv, needle):
    d = clip
    rc, _, err = _run(capsys, d / "in.avi", "--model", d / "lens.json", *[a.format(d=d) for a in argv])
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_other_bad_inputs(clip, capsys, monkeypatch):
    d = clip
    (d / "junk.avi").write_bytes(b"not a video at all" * 100)
    for argv, needle in [([d / "junk.avi", "--out", d / "o.mkv"], "cannot open video"),
                         ([d / "nothing_*.png", "--out", d / "o.mkv"], "no images match"),
                         ([d / "dec" / "f0.png", "--frames", "0:2", "--out", d / "o.png"], "--frames"),
                         ([d / "empty", "--out", d / "o.mkv"], "not found")]:
        rc, _, err = _run(capsys, argv[0], "--model", d / "lens.json", *argv[1:])
        assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, (argv, err)
    # an output that does not fit in the memory available is refused before any map is built
    monkeypatch.setattr(maps, "available_memory", lambda: 50 << 20)
    rc, _, err = _run(capsys, d / "dec" / "f0.png", "--model", d / "lens.json", "--size", "4000", "--out", d / "o.png")
    assert rc == 2 and "GiB" in err and "memory" in err and len(err.strip().splitlines()) == 1, err
    rc, _, err = _run(capsys, d / "in.avi", "--model", d / "lens.json", "--size", "4000", "--out", d / "o.mkv")
    assert rc == 2 and "memory" in err, err
    assert not (d / "o.mkv").exists()


def test_help_recommends_prefilter(capsys):
    with pytest.raises(SystemExit):
        main(["correct", "--help"])
    out = capsys.readouterr().out
    assert "prefilter" in out and "video" in out and "--frames" in out and "--every" in out
