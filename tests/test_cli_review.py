"""Issue 26, items 7-12 and 14: the command line as a new user meets it.

Bad input is one line on stderr (file descriptor 2 included: libjpeg's and
libpng's own messages must not leak, hence ``capfd``) and exit code 2;
outputs are checked before any work and nothing half-written is left; every
image format the help lists is written and read back; the project's own
outputs (EXR renders, 16-bit sequences) chain into ``correct``.
"""
import os
import re

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import make_view, view_at_scale
from harness.cli import calibrate as calibrate_cli
from harness.cli import main
from scenes import imageio
from scenes.render import write_images
from solvers import pipeline
from tests.conftest import ROOT


def _rc(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as e:
        return e.code


def _run(capfd, *argv):
    rc = _rc(argv)
    cap = capfd.readouterr()
    return rc, cap.out, cap.err.strip().splitlines()


def _picture(w=48, h=40, seed=0):
    """A smooth random BGR picture in [0, 1] (float64)."""
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.random((h, w, 3)), (0, 0), 2.0)


@pytest.fixture
def fish(tmp_path):
    """A 48x40 equisolid lens file and an 8-bit fisheye picture for it."""
    L.save(L.preset("equisolid", (48, 40)), tmp_path / "lens.json")
    cv2.imwrite(str(tmp_path / "fish.png"), np.round(_picture() * 255).astype(np.uint8))
    return tmp_path


def _cut(src, dst, frac=1 / 3):
    data = src.read_bytes()
    dst.write_bytes(data[:int(len(data) * frac)])


# -- 7, 8: calibrate --------------------------------------------------------------------------


def test_calibrate_lines_given_a_lens_file(fish, capfd):
    rc, _, err = _run(capfd, "calibrate", fish / "fish.png", "--lines", fish / "lens.json", "--out", fish / "o")
    assert rc == 2 and len(err) == 1 and "a lens file" in err[0] and "truth.json" in err[0], err
    (fish / "other.json").write_text('{"a": 1}')
    rc, _, err = _run(capfd, "calibrate", fish / "fish.png", "--lines", fish / "other.json", "--out", fish / "o")
    assert rc == 2 and len(err) == 1 and "not a render's truth" in err[0], err


def test_calibrate_out_is_a_file_refused_before_the_work(fish, capfd, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("calibrated although --out cannot be written")

    monkeypatch.setattr(calibrate_cli.pipeline, "calibrate", no_work)
    (fish / "taken").write_text("a file")
    rc, _, err = _run(capfd, "calibrate", fish / "fish.png", "--out", fish / "taken")
    assert rc == 2 and len(err) == 1 and "exists and is not a folder" in err[0], err
    rc, _, err = _run(capfd, "calibrate", fish / "fish.png", "--out", fish / "taken" / "sub")
    assert rc == 2 and len(err) == 1 and "not a folder" in err[0], err


# -- 9: EXR, and every listed format ----------------------------------------------------------


@pytest.mark.parametrize("ext", imageio.READ_EXTS)
def test_every_listed_format_is_written_and_read_back(tmp_path, ext):
    pic = _picture()
    grey = ext == ".pgm"
    if ext in imageio.WRITE_DEPTHS:       # through the project's writer, at the deepest depth the format holds
        deep = np.dtype(imageio.WRITE_DEPTHS[ext][0])
        src = pic.astype(np.float32) if deep.kind == "f" else np.round(pic * np.iinfo(deep).max).astype(deep)
        assert imageio.write_image(tmp_path / f"x{ext}", src) is None
    else:                                  # read only: written by OpenCV, 8 bit
        src = np.round(pic * 255).astype(np.uint8)
        src = cv2.cvtColor(src, cv2.COLOR_BGR2GRAY) if grey else src
        assert cv2.imwrite(str(tmp_path / f"x{ext}"), src)
    back = imageio.read_image(tmp_path / f"x{ext}")
    assert back.shape == src.shape and back.dtype == src.dtype
    full = 1.0 if src.dtype.kind == "f" else np.iinfo(src.dtype).max
    err = np.abs(back.astype(np.float64) - src.astype(np.float64)) / full
    lossy = {".jpg": 0.05, ".jpeg": 0.05, ".jpe": 0.05, ".webp": 0.05, ".jp2": 0.05, ".hdr": 0.01, ".pic": 0.01}
    assert err.mean() <= lossy.get(ext, 0.0), (ext, err.mean())   # lossless formats: bit for bit


def test_help_formats_are_the_tested_ones(capsys):
    names = {"PNG": ".png", "JPEG": ".jpg", "TIFF": ".tif", "OpenEXR": ".exr", "BMP": ".bmp", "WebP": ".webp",
             "HDR": ".hdr", "PFM": ".pfm", "PNM": ".pnm", "JPEG 2000": ".jp2"}
    listed = [f.strip() for f in re.sub(r"\s*\([^)]*\)", "", imageio.FORMATS_TEXT).split(",")]
    assert listed and all(names[f] in imageio.READ_EXTS for f in listed), listed
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    assert "OpenEXR (float)" in re.sub(r"\s+", " ", capsys.readouterr().out)


def test_exr_of_a_render_is_read(tmp_path):
    """The renderer's own writer (image.exr beside image.png), read back by the calibration's reader."""
    rgb = _picture(seed=1)[..., ::-1].astype(np.float32) * 0.9
    write_images(str(tmp_path), rgb)
    exr = pipeline.read_image(str(tmp_path / "image.exr"))
    png = pipeline.read_image(str(tmp_path / "image.png"))
    assert exr.dtype == np.float32 and exr.shape == png.shape
    assert np.abs(exr - png / 65535.0).max() <= 0.5 / 65535 + 1e-7      # the same image, BGR both
    assert np.abs(exr - rgb[..., ::-1]).max() == 0.0


def test_a_render_folder_as_a_sequence(fish, capfd):
    """A render's folder (image.exr, image.png, truth.json) given to correct: two frames, the same picture."""
    rend = fish / "render"
    rend.mkdir()
    write_images(str(rend), _picture()[..., ::-1].astype(np.float32))
    (rend / "truth.json").write_text("{}")
    rc, out, err = _run(capfd, "correct", rend, "--model", fish / "lens.json", "--out", fish / "seq" / "f_%02d.png",
                        "--no-progress")
    assert rc == 0 and "wrote 2 frames" in out, err
    assert len(err) == 1 and err[0].startswith("note: ") and "float32" in err[0], err    # said once
    a, b = (cv2.imread(str(fish / "seq" / f"f_{i:02d}.png"), cv2.IMREAD_UNCHANGED) for i in (0, 1))
    assert a.dtype == b.dtype == np.uint16
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2      # EXR frame vs its 16-bit PNG: quantisation


# -- 10: truncated images ---------------------------------------------------------------------


@pytest.mark.parametrize("ext", [".jpg", ".png", ".exr"])
def test_truncated_image_one_line_exit_2(fish, capfd, ext):
    """A JPEG cut short decodes half grey with only libjpeg's warning; a PNG of several data chunks cut
    short made libpng print a line of its own before ours."""
    noise = np.random.default_rng(0).integers(0, 256, (128, 128, 3), dtype=np.uint8)    # 49 kB as PNG
    imageio.write_image(fish / f"whole{ext}", cv2.imread(str(fish / "fish.png")) if ext != ".png" else noise)
    _cut(fish / f"whole{ext}", fish / f"cut{ext}")
    rc, _, err = _run(capfd, "correct", fish / f"cut{ext}", "--model", fish / "lens.json", "--out", fish / "o.png")
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: cannot read image"), err
    assert not (fish / "o.png").exists()
    rc, _, err = _run(capfd, "calibrate", fish / f"cut{ext}", "--out", fish / "cal")
    assert rc == 2 and len(err) == 1 and "cannot read image" in err[0], err
    if ext == ".jpg":
        assert "truncated" in err[0] and "Premature end of JPEG file" in err[0]


def test_reading_from_threads(fish, capfd):
    """Threads reading at once (a Dask worker's): each gets its own image or error, and stderr is
    back where it was afterwards."""
    from concurrent.futures import ThreadPoolExecutor

    imageio.write_image(fish / "a.exr", _picture().astype(np.float32))
    imageio.write_image(fish / "b.jpg", np.round(_picture() * 255).astype(np.uint8))
    _cut(fish / "b.jpg", fish / "b.jpg")

    def read(p):
        try:
            return imageio.read_image(p).dtype.name
        except Exception as e:
            return type(e).__name__

    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(read, [fish / "a.exr", fish / "b.jpg"] * 8))
    assert got == ["float32", "UsageError"] * 8
    capfd.readouterr()
    os.write(2, b"still here\n")
    assert capfd.readouterr().err == "still here\n"


@pytest.mark.parametrize("out", ["s.avi", "frames/f_%03d.png"])
def test_truncated_frame_in_a_sequence(fish, capfd, out):
    frames = fish / "jpg"
    frames.mkdir()
    for i in range(3):
        cv2.imwrite(str(frames / f"f{i}.jpg"), np.round(_picture(seed=i) * 255).astype(np.uint8))
    _cut(frames / "f1.jpg", frames / "f1.jpg")
    rc, _, err = _run(capfd, "correct", frames, "--model", fish / "lens.json", "--out", fish / out, "--no-progress")
    assert rc == 2 and len(err) == 1 and "frame 1" in err[0] and "truncated" in err[0], err
    if out.endswith(".avi"):              # closed: it plays up to the bad frame, which is not in it
        cap = cv2.VideoCapture(str(fish / out))
        n = 0
        while cap.read()[0]:
            n += 1
        cap.release()
        assert n == 1
    else:                                 # frame 0 only, and no half-written file under any name
        assert sorted(p.name for p in (fish / "frames").iterdir()) == ["f_000.png"]


# -- 11: the cube's faces ---------------------------------------------------------------------


def test_cubemap_all_faces_without_size(fish, capfd):
    m = L.load(fish / "lens.json")
    rc, out, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "lens.json", "--view", "cubemap",
                        "--scale", "1.5", "--out", fish / "cube_{face}.png")
    assert rc == 0 and out.count("wrote") == 6, err
    seen = ("front", "right", "left", "up", "down")          # a 185 deg lens does not see the back face's centre
    n = max(view_at_scale(m, "cubemap", 1.5, face=f, yaw=0.0, pitch=0.0).width for f in seen)
    for f in (*seen, "back"):
        assert cv2.imread(str(fish / f"cube_{f}.png")).shape == (n, n, 3), f
    # a lens that sees no face's centre: refused before anything is written
    L.save(L.preset("equidistant", (48, 40), 60.0), fish / "narrow.json")
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "narrow.json", "--view", "cubemap",
                      "--yaw", "45", "--out", fish / "n_{face}.png")
    assert rc == 2 and len(err) == 1 and "--size" in err[0], err
    assert not list(fish.glob("n_*.png"))
    # an output that cannot be written (the left face's folder is a file) is refused before the first face
    (fish / "left_dir").write_text("a file")
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "lens.json", "--view", "cubemap",
                      "--size", "16", "--out", fish / "{face}_dir" / "c.png")
    assert rc == 2 and len(err) == 1 and "left_dir exists and is not a folder" in err[0], err
    assert sorted(p.name for p in fish.glob("*_dir")) == ["left_dir"]      # no face, not even a folder


# -- 12: a rendered 16-bit sequence into a video -----------------------------------------------


def test_rendered_16bit_sequence_into_a_video(fish, capfd):
    """The renderer's sequence layout (fisheye/NNNN/image.png, 16 bit) as a glob, into lossless FFV1:
    converted to 8 bit with one note, every frame, in frame order (0002 before 0010)."""
    order = ["0000", "0002", "0010"]
    for k, name in enumerate(order):
        d = fish / "seq" / "fisheye" / name
        d.mkdir(parents=True)
        write_images(str(d), np.full((40, 48, 3), 0.2 + 0.3 * k, np.float32))
    rc, out, err = _run(capfd, "correct", fish / "seq" / "fisheye" / "*" / "image.png", "--model",
                        fish / "lens.json", "--size", "32", "--out", fish / "v.mkv", "--no-progress")
    assert rc == 0 and "wrote 3 frames" in out, err
    assert len(err) == 1 and err[0].startswith("note: ") and "uint16" in err[0] and "8-bit" in err[0], err
    cap = cv2.VideoCapture(str(fish / "v.mkv"))
    got = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        got.append(f[16, 16].astype(int))
    cap.release()
    assert [int(round(g.mean())) for g in got] == [round(255 * (0.2 + 0.3 * k)) for k in range(3)]


# -- 14: smaller ------------------------------------------------------------------------------


def test_model_given_an_image(fish, capfd):
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "fish.png", "--out", fish / "o.png")
    assert rc == 2 and len(err) == 1 and "not a lens file" in err[0] and "PNG image" in err[0], err
    assert "codec" not in err[0]


def test_out_with_unknown_extension_lists_the_extensions(fish, capfd):
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "lens.json", "--out", fish / "o.xyz")
    assert rc == 2 and len(err) == 1 and ".png" in err[0] and ".exr" in err[0] and ".jpg" in err[0], err
    assert "OpenCV(" not in err[0] and "loadsave" not in err[0]


def test_out_folder_created_or_the_reason_said(fish, capfd):
    # a missing folder is made, for one image and for numbered images alike
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "lens.json",
                      "--out", fish / "new" / "deep" / "o.png")
    assert rc == 0 and (fish / "new" / "deep" / "o.png").is_file(), err
    seq = fish / "frames"
    seq.mkdir()
    for i in range(2):
        cv2.imwrite(str(seq / f"f{i}.png"), cv2.imread(str(fish / "fish.png")))
    rc, _, err = _run(capfd, "correct", seq, "--model", fish / "lens.json", "--out", fish / "pano" / "pano_%05d.png",
                      "--no-progress")
    assert rc == 0 and sorted(p.name for p in (fish / "pano").iterdir()) == ["pano_00000.png", "pano_00001.png"], err
    # a folder that cannot be made: which part is in the way, and nothing else
    rc, _, err = _run(capfd, "correct", fish / "fish.png", "--model", fish / "lens.json",
                      "--out", fish / "fish.png" / "o.png")
    assert rc == 2 and len(err) == 1 and "exists and is not a folder" in err[0], err
    assert "unknown extension" not in err[0]


def test_correct_help_gives_each_default_once(capsys):
    with pytest.raises(SystemExit):
        main(["correct", "--help"])
    raw = capsys.readouterr().out
    text = re.sub(r"\s+", " ", raw)
    assert "(default: None)" not in text and "(default: False)" not in text
    options = re.split(r"\n(?=  -)", raw.split("options:")[-1])          # one entry per option
    twice = [o for o in options if o.count("default") > 1]
    assert not twice, twice
    assert "(default: perspective)" in text and "(default: bilinear)" in text


def test_readme_gives_the_realistic_suite_one_time():
    text = re.sub(r"\s+", " ", (ROOT / "README.md").read_text())
    times = set()
    for m in re.finditer(r"--suite realistic", text):
        near = text[m.start():m.start() + 400]
        times |= set(re.findall(r"\d+ min \d+ s|about \d+ minutes", near))
    assert len(times) == 1, times
