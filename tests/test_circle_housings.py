"""The image circle on grey and bright housings, touching or crossing the frame, with soft vignetted
rims (issue 23, item 1): renders scored against their exact circles, and the detector's own smoothing
bias on a synthetic disc.  Every threshold has its measured value beside it."""
import math

import cv2
import numpy as np
import pytest

from scenes import effects as E
from solvers.circle import image_circle

# -- the detector's smoothing bias (no Mitsuba) -------------------------------------------------


def _disc(n, R, kind, rim_width=0.0, offset=(0.0, 0.0), seed=1):
    """A textured disc of radius R (1-px antialiased edge) in a housing, through the effects' housing."""
    rng = np.random.default_rng(seed)
    c = ((n - 1) / 2 + offset[0], (n - 1) / 2 + offset[1])
    r, _ = E.radius_azimuth((n, n), c)
    yy, xx = np.mgrid[0:n, 0:n]
    scene = 0.4 + 0.3 * E.value_noise((n, n), n / 10, rng) + 0.3 * ((np.sin(xx / 7.0) > 0.9) | (np.sin(yy / 9.0) > 0.9))
    scene = np.clip(scene * np.clip(R - r + 0.5, 0.0, 1.0), 0, 1)[..., None].repeat(3, 2).astype(np.float32)
    out = E.housing(scene, c, R, kind, rim_width, 0.0, seed)
    return (np.clip(out, 0, 1) * 255).astype(np.uint8), c


@pytest.mark.parametrize("kind", ["grey", "bright"])
@pytest.mark.parametrize("r_frac,offset", [(0.96, (0, 0)), (0.99, (0, 0)), (1.03, (0, 0)), (1.0, (15, -10))])
def test_sharp_rim_in_a_housing_is_not_pushed_outwards(kind, r_frac, offset):
    # before the fix the radius came out 0.60-0.79 % too large (2.4-3.1 px at R = 400: the foot of the
    # rim after the profiles' own Gaussian smoothing, 1.175 sigma outside the rim); measured after:
    # 0.03-0.11 %
    n = 800
    R = r_frac * n / 2
    img, c = _disc(n, R, kind, offset=offset)
    ic = image_circle(img)
    assert ic.confident and ic.status in ("full", "clipped")
    assert math.hypot(ic.cx - c[0], ic.cy - c[1]) < 0.002 * R and abs(ic.R - R) < 0.002 * R


# -- renders with the exact circle ----------------------------------------------------------------

CASES = [
    # (housing, sensor format, rim width px, vignetting, extra effects)
    ("grey", "tight", 0.0, 0.0, {}),
    ("bright", "tight", 6.0, 0.5, {}),
    ("grey", "overfill", 6.0, 0.5, {}),
    ("bright", "overfill", 0.0, 0.0, {}),
    ("bright", "cropped", 4.0, 0.3, {}),
    ("grey", "tight", 8.0, 0.6, {"shot_noise": True, "full_well": 500.0, "read_noise": 3.0, "jpeg": 85}),
]


@pytest.mark.parametrize("housing,fmt,rim,vig,extra", CASES)
def test_render_circle_on_housings_touching_the_frame(housing, fmt, rim, vig, extra, tmp_path):
    from scenes import render as R
    lens = E.format_lens("equisolid", 320, 185.0, fmt)
    res = R.render_fisheye("room", lens, out_dir=tmp_path, spp=4, seed=0, vignetting=vig, use_cache=False,
                           effects={"housing": housing, "rim_width": rim, "sensor_format": fmt, **extra})
    img = cv2.imread(res["image.png"], cv2.IMREAD_UNCHANGED)
    cx, cy, Rt = lens.image_circle()
    ic = image_circle(img)
    assert ic.confident and ic.status != "full-frame", ic.reason
    assert ic.status == ("full" if fmt == "tight" else "clipped")
    err_c, err_r = math.hypot(ic.cx - cx, ic.cy - cy), abs(ic.R - Rt)
    assert err_c < 0.01 * Rt and err_r < 0.01 * Rt, (err_c, err_r, Rt)
    # the stated uncertainty covers the error within 3 sigma
    assert err_r < 3 * ic.sigma_radius_px + 0.5 and err_c < 3 * ic.sigma_centre_px + 0.5
