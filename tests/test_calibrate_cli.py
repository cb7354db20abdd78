"""``python -m harness calibrate``: outputs on good input, one line and exit 2 on degenerate input."""
import json

import cv2
import numpy as np
import pytest

from core import lens
from harness.cli import main
from metrics.accuracy import angular_error
from tests.synth import synth_room


def _run(argv, capsys):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


def _draw_lines(lens_model, segments, size):
    """Bright disc with dark antialiased images of the given 3D segments (camera frame)."""
    w, h = size
    ss = 4
    img = np.zeros((h * ss, w * ss), np.uint8)
    cx, cy, R = lens_model.image_circle()
    cv2.circle(img, (int((cx + 0.5) * ss * 16), int((cy + 0.5) * ss * 16)), int(R * ss * 16), 200, -1,
               cv2.LINE_AA, 4)
    for a, b in segments:
        t = np.linspace(0, 1, 800)[:, None]
        px, ok = lens_model.project(np.asarray(a) * (1 - t) + np.asarray(b) * t)
        q = np.round(((px[ok] + 0.5) * ss - 0.5) * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [q], False, 40, 2 * ss, cv2.LINE_AA, 4)
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)


@pytest.fixture(scope="module")
def room_png(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    m = lens.preset("equisolid", (320, 320), principal_point=(161.2, 158.7))
    s = synth_room(m, noise=2.0, seed=0)
    p = d / "room.png"
    cv2.imwrite(str(p), s.image)
    return p, m


def test_calibrate_synthetic_room(room_png, tmp_path, capsys):
    p, m = room_png
    out = tmp_path / "out"
    rc, err = _run(["calibrate", str(p), "--out", str(out)], capsys)
    assert rc == 0, err
    for f in ("model.json", "lines.png", "curves.json", "diagnostics.json"):
        assert (out / f).is_file()
    est = lens.load(str(out / "model.json"))
    d = json.loads((out / "diagnostics.json").read_text())
    assert d["solver"] == "auto" and d["circle"]["method"] == "auto (full)"
    sel = d["fit"]["selection"]
    assert sel["chosen"] == d["fit"]["chosen_solver"] and len(sel["candidates"]) == 6
    assert d["circle"]["measurement"]["confident"] and d["status"] == "ok" and not d["flags"]
    assert d["lines"]["n_curves"] >= 30                         # measured 59
    e = angular_error(m, est)
    assert e["mean"] < 20.0      # measured 6.7 arcmin at 320 px (1 px = 55 arcmin)
    assert "perspective" in d.get("corrected", {}) and (out / "corrected_perspective.png").is_file()


def test_calibrate_paper_solver_runs(room_png, tmp_path, capsys):
    p, m = room_png
    rc, err = _run(["calibrate", str(p), "--solver", "paper", "--no-correct", "--out", str(tmp_path / "o")],
                   capsys)
    # the paper's exact method runs, but its result slides along the ambiguity valley (measured
    # 627 arcmin mean error here, see method.md): flagged, exit 3, the model and diagnostics written
    assert rc == 3 and err and all(e.startswith("flagged: ") for e in err), err
    assert "--fov" in err[0] and "valley" in err[0]
    assert lens.load(str(tmp_path / "o" / "model.json")).name == "paper_poly"
    d = json.loads((tmp_path / "o" / "diagnostics.json").read_text())
    assert d["status"] == "flagged" and d["observability"]["valley_px_2sigma"] > 2.0


def test_missing_and_unreadable_image(tmp_path, capsys):
    rc, err = _run(["calibrate", str(tmp_path / "nope.png"), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "cannot read image" in err[0]
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    rc, err = _run(["calibrate", str(bad), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "cannot read image" in err[0]


def test_no_image_circle(tmp_path, capsys):
    p = tmp_path / "flat.png"
    cv2.imwrite(str(p), np.full((200, 200), 120, np.uint8))
    rc, err = _run(["calibrate", str(p), "--out", str(tmp_path / "o")], capsys)
    # no rim: a full-frame image, and with no lines in it one clear error
    assert rc == 2 and len(err) == 1 and "fewer than three usable curves" in err[0]
    rc, err = _run(["calibrate", str(p), "--circle", "1,2", "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "--circle" in err[0]


def test_fewer_than_three_curves(tmp_path, capsys):
    m = lens.preset("equidistant", (256, 256))
    img = _draw_lines(m, [([-1, -0.4, 1], [1, -0.4, 1]), ([-1, 0.5, 1], [1, 0.5, 1])], (256, 256))
    p = tmp_path / "two.png"
    cv2.imwrite(str(p), img)
    rc, err = _run(["calibrate", str(p), "--solver", "paper", "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "fewer than three usable curves" in err[0]


def test_all_curves_through_the_centre(tmp_path, capsys):
    m = lens.preset("equidistant", (256, 256))
    segs = []
    for a in np.radians([10, 55, 100, 145]):           # lines meeting the optical axis: radial images
        d = np.array([np.cos(a), np.sin(a), 0.0])
        segs.append((np.array([0, 0, 1.0]) + 0.15 * d, np.array([0, 0, 1.0]) + 3.0 * d))
        segs.append((np.array([0, 0, 1.0]) - 0.15 * d, np.array([0, 0, 1.0]) - 3.0 * d))
    img = _draw_lines(m, segs, (256, 256))
    p = tmp_path / "radial.png"
    cv2.imwrite(str(p), img)
    rc, err = _run(["calibrate", str(p), "--solver", "paper", "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "centre" in err[0]


def test_too_few_families_for_manhattan(tmp_path, capsys):
    m = lens.preset("equidistant", (256, 256))
    segs = [([-3, y, 1.0], [3, y, 1.0]) for y in (-0.9, -0.5, -0.2, 0.3, 0.7)]   # one family only
    img = _draw_lines(m, segs, (256, 256))
    p = tmp_path / "one_family.png"
    cv2.imwrite(str(p), img)
    rc, err = _run(["calibrate", str(p), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and len(err) == 1 and "families" in err[0]


def test_lines_from_truth_json(tmp_path, capsys):
    render = pytest.importorskip("scenes.render")
    m = lens.preset("equisolid", (256, 256))
    r = render.render_fisheye("room", m, spp=16, seed=0, out_dir=str(tmp_path / "r"), use_cache=False)
    out = tmp_path / "o"
    rc, err = _run(["calibrate", r["image.png"], "--lines", r["truth.json"], "--no-correct", "--out", str(out)],
                   capsys)
    assert rc == 0, err
    d = json.loads((out / "diagnostics.json").read_text())
    assert d["circle"]["method"] == "truth" and d["lines"]["n_curves"] >= 50   # measured 85
    assert angular_error(m, lens.load(str(out / "model.json")))["mean"] < 2.0   # measured 0.17 arcmin
