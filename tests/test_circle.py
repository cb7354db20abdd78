"""Image circle: the paper's tangent method against the robust sub-pixel fit, measured on truth."""
import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from solvers.circle import circle_robust, circle_tangent
from tests.synth import synth_room


def _err(found, truth):
    return float(np.hypot(found[0] - truth[0], found[1] - truth[1])), float(found[2] - truth[2])


@pytest.fixture(scope="module")
def synth():
    m = lens.preset("equisolid", (256, 256), principal_point=(130.3, 125.6))
    return m, synth_room(m, noise=2.0, seed=1)


@pytest.fixture(scope="module")
def synth_dark():
    m = lens.preset("equisolid", (256, 256), principal_point=(130.3, 125.6))
    # the left half of the scene fades to black beyond 70 deg: no rim contrast there
    return m, synth_room(m, noise=2.0, seed=1, dark_rim_deg=70.0)


def test_tangent_and_robust_on_a_lit_rim(synth):
    m, s = synth
    truth = m.image_circle()
    dc, dr = _err(circle_tangent(s.image), truth)
    assert dc < 0.75 and abs(dr) < 0.75      # integer tangents; measured 0.22 px, 0.12 px
    dc, dr = _err(circle_robust(s.image), truth)
    assert dc < 0.1 and abs(dr) < 0.1        # measured 0.03 px, 0.05 px


def test_tangent_fails_where_the_rim_is_dark_robust_does_not(synth_dark):
    m, s = synth_dark
    truth = m.image_circle()
    dc, dr = _err(circle_tangent(s.image), truth)
    assert dc > 5.0                          # the paper's method is biased: measured 10.2 px
    dc, dr = _err(circle_robust(s.image), truth)
    assert dc < 0.25 and abs(dr) < 0.25      # measured 0.10 px, 0.12 px


def test_robust_returns_an_ellipse_too(synth):
    m, s = synth
    (cx, cy, R), ((ex, ey), (a, b), ang) = circle_robust(s.image, return_ellipse=True)
    assert abs(ex - cx) < 0.2 and abs(ey - cy) < 0.2   # measured 0.003 px
    assert abs(0.25 * (a + b) - R) < 0.3      # full axis lengths; measured 0.003 px


def test_no_circle_is_a_usage_error():
    flat = np.full((128, 128), 90, np.uint8)
    with pytest.raises(UsageError):
        circle_tangent(flat)
    with pytest.raises(UsageError):
        circle_robust(flat)
    # a full-frame fisheye: the scene fills the frame, no rim anywhere
    m = lens.preset("equidistant", (256, 256), fov_deg=185)
    full = lens.preset("equidistant", (256, 256), fov_deg=185).with_params(f=m.f * 2.0)
    img = synth_room(full, noise=1.0).image
    with pytest.raises(UsageError):
        circle_tangent(img)
    with pytest.raises(UsageError):
        circle_robust(img)


def test_real_190deg_views_agree(shared_real):
    """Eight views of one 190-deg lens: the robust circle must be the same in all of them."""
    import cv2

    paths = sorted((shared_real / "ocamcalib190").glob("Fisheye190deg*.jpg"))
    if not paths:
        pytest.skip("ocamcalib190 images absent")
    c = np.array([circle_robust(cv2.imread(str(p))) for p in paths])
    assert np.ptp(c[:, 0]) < 2.5 and np.ptp(c[:, 1]) < 2.5 and np.ptp(c[:, 2]) < 1.5
    # measured spread 1.3, 1.3, 0.6 px; circle ~ (358.0, 243.5, 292.2)
    with pytest.raises(UsageError):           # cut by the frame top and bottom: no four tangents
        circle_tangent(cv2.imread(str(paths[0])))


def test_real_full_frame_has_no_circle(shared_real):
    import cv2

    p = shared_real / "ladybug" / "Ladybug1.jpg"
    if not p.exists():
        pytest.skip("ladybug image absent")
    with pytest.raises(UsageError):
        circle_robust(cv2.imread(str(p)))


def _render(scene, tmp, **kw):
    import json

    import cv2

    render = pytest.importorskip("scenes.render")
    m = lens.preset("equisolid", (256, 256))
    r = render.render_fisheye(scene, m, spp=16, seed=0, out_dir=str(tmp / scene), use_cache=False, **kw)
    truth = json.loads(open(r["truth.json"]).read())
    return cv2.imread(r["image.png"], cv2.IMREAD_UNCHANGED), truth["circle"]


def test_render_room(tmp_path):
    img, truth = _render("room", tmp_path)
    dc, dr = _err(circle_tangent(img), truth)
    assert dc < 0.75 and abs(dr) < 0.75      # measured 0.0 px, 0.12 px (centred disc, integer tangents)
    dc, dr = _err(circle_robust(img), truth)
    assert dc < 0.1 and abs(dr) < 0.1        # measured 0.03 px, 0.02 px


def test_render_darkroom_with_sensor_noise(tmp_path):
    """Dim rim (0.03) under noise sigma 0.02: the threshold region floods the frame, the
    tangents are gone; the rim fit still finds the circle."""
    img, truth = _render("darkroom", tmp_path, noise=0.02)
    with pytest.raises(UsageError):
        circle_tangent(img)                  # measured: the region touches the frame
    dc, dr = _err(circle_robust(img), truth)
    assert dc < 0.5 and abs(dr) < 0.5        # measured 0.18 px, 0.17 px
