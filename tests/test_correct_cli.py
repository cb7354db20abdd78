"""``python -m harness correct``: outputs, sizes, and one-line errors with exit code 2."""

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import centre_magnification, make_view
from harness.cli import main


@pytest.fixture
def files(tmp_path):
    m = L.preset("equisolid", (200, 160))
    L.save(m, tmp_path / "lens.json")
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (160, 200, 3), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "fish.png"), img)
    return m, tmp_path


def _run(capsys, *argv):
    rc = main(["correct", *map(str, argv)])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_perspective_at_scale(files, capsys):
    m, d = files
    out = d / "out.png"
    rc, so, _ = _run(capsys, d / "fish.png", "--model", d / "lens.json", "--view", "perspective", "--fov", 100,
                     "--scale", 2, "--interp", "bilinear", "--out", out, "--mask", d / "mask.png")
    assert rc == 0 and "wrote" in so
    img = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    v = make_view("perspective", img.shape[1], img.shape[0], fov_deg=100)
    assert abs(centre_magnification(m, v) / 2 - 1) < 1 / img.shape[1]
    assert cv2.imread(str(d / "mask.png"), cv2.IMREAD_UNCHANGED).shape == img.shape[:2]


@pytest.mark.parametrize("view", ["equirect", "cylindrical"])
@pytest.mark.parametrize("interp", ["mipmap", "aniso", "lanczos4", "bilinear_fixed", "supersample"])
def test_panoramas(files, capsys, view, interp):
    _, d = files
    rc, _, _ = _run(capsys, d / "fish.png", "--model", d / "lens.json", "--view", view, "--scale", 0.5,
                    "--interp", interp, "--grey", "--out", d / "p.png")
    assert rc == 0
    img = cv2.imread(str(d / "p.png"), cv2.IMREAD_UNCHANGED)
    assert img.ndim == 2
    if view == "equirect":   # the paper's rectangular image of the full 185 deg disc: square pixels, square image
        assert abs(img.shape[0] - img.shape[1]) <= 1
    # 220 deg of longitude: the ends of the horizon lie outside the 185 deg lens and get the fill
    rc, _, _ = _run(capsys, d / "fish.png", "--model", d / "lens.json", "--view", view, "--fov", 220,
                    "--scale", 0.5, "--interp", interp, "--fill", "7,8,9", "--out", d / "q.png")
    img = cv2.imread(str(d / "q.png"), cv2.IMREAD_UNCHANGED)
    assert rc == 0 and tuple(img[img.shape[0] // 2, 0]) == (7, 8, 9)


def test_cubemap_all_faces_and_size(files, capsys):
    _, d = files
    rc, so, _ = _run(capsys, d / "fish.png", "--model", d / "lens.json", "--view", "cubemap", "--size", 40,
                     "--out", d / "cube_{face}.png")
    assert rc == 0 and so.count("wrote") == 6
    for face in ("front", "right", "back", "left", "up", "down"):
        assert cv2.imread(str(d / f"cube_{face}.png")).shape == (40, 40, 3)
    back = cv2.imread(str(d / "cube_back.png"))
    assert np.all(back == 0)                 # a 185 deg lens sees nothing behind it
    rc, _, _ = _run(capsys, d / "fish.png", "--model", d / "lens.json", "--view", "cubemap", "--face", "left",
                    "--size", "48x48", "--out", d / "left.png")
    assert rc == 0 and cv2.imread(str(d / "left.png")).shape == (48, 48, 3)


def _rc(argv):
    """Exit code of the CLI (argparse errors exit through SystemExit)."""
    try:
        return main([str(x) for x in argv])
    except SystemExit as e:
        return e.code


@pytest.mark.parametrize("extra,needle", [
    (["--view", "fisheye"], "invalid choice"),
    (["--interp", "area"], "invalid choice"),
    (["--scale", "0"], "scale"),
    (["--scale", "-2"], "scale"),
    (["--size", "0x10"], "size"),
    (["--scale", "1", "--size", "10"], "not both"),
    (["--yaw", "175"], "centre"),
    (["--view", "cubemap", "--size", "10x20"], "square"),
    (["--interp", "aniso", "--taps", "0"], "taps"),
    (["--view", "cubemap", "--fov", "100"], "90 deg"),
])
def test_bad_input_one_line_exit_2(files, capsys, extra, needle):
    _, d = files
    rc = _rc(["correct", d / "fish.png", "--model", d / "lens.json", "--out", d / "o.png", *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_bad_files_one_line_exit_2(files, capsys, tmp_path):
    m, d = files
    (d / "bad.json").write_text("{not json")
    (d / "notimg.png").write_text("hello")
    L.save(L.preset("equisolid", (100, 100)), d / "other.json")
    cases = [
        (["correct", d / "fish.png", "--model", d / "bad.json", "--out", d / "o.png"], "JSON"),
        (["correct", d / "fish.png", "--model", d / "missing.json", "--out", d / "o.png"], "not found"),
        (["correct", d / "notimg.png", "--model", d / "lens.json", "--out", d / "o.png"], "cannot read"),
        (["correct", d / "nothere.png", "--model", d / "lens.json", "--out", d / "o.png"], "not found"),
        (["correct", d / "fish.png", "--model", d / "other.json", "--out", d / "o.png"], "lens model is for"),
        (["correct", d / "fish.png", "--model", d / "lens.json", "--out", d / "o.unknownext"], "cannot write"),
    ]
    for argv, needle in cases:
        rc = _rc(argv)
        err = capsys.readouterr().err
        assert rc == 2, argv
        assert needle in err and len(err.strip().splitlines()) == 1, err


def test_help_lists_methods(capsys):
    with pytest.raises(SystemExit):
        main(["correct", "--help"])
    out = capsys.readouterr().out
    for meth in ("bilinear", "mipmap", "aniso", "supersample", "bilinear_fixed"):
        assert meth in out
