"""A new lens model, defined in a temporary module through the registration API, end to end:
JSON, round trip, Jacobians and recovery by the great-circle fit.  Registered only for the test."""
import importlib.util
import json
import math
import sys

import numpy as np
import pytest

from core import lens
from metrics.accuracy import angular_error
from solvers.fit import fit_curves
from solvers.oracle import from_truth, synthetic_room

MODULE = '''
"""r = f sin(a theta) / a: orthographic at a = 1, equisolid-like at a = 1/2, equidistant as a -> 0."""
import math

import numpy as np

from core.lens import Param, RadialLens, register
from core.lens.base import focal


@register
class SineFisheye(RadialLens):
    name = "test_sine_fisheye"
    params_spec = (focal(), Param("a", "distortion", "angle scale", default=0.5, lower=0.05, upper=0.95))
    max_fov_deg = 360.0

    def g(self, theta):
        return np.sin(self.a * theta) / self.a

    def dg(self, theta):
        return np.cos(self.a * theta)

    def dg_dparams(self, theta):
        at = self.a * theta
        return ((theta * np.cos(at) - np.sin(at) / self.a) / self.a)[:, None]

    def theta_of_r(self, ops, r):
        s = self.a * r / self.f
        return ops.asin(s) / self.a, s <= 1.0

    @classmethod
    def initial(cls, image_size, circle, theta):
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"f": R * 0.5 / math.sin(0.5 * theta), "a": 0.5},
                   check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = 0.48 * min(image_size) if R is None else R
        a = 0.7
        return cls(image_size, principal_point, fov_deg, {"f": R * a / math.sin(a * math.radians(fov_deg) / 2), "a": a})
'''


@pytest.fixture
def sine_fisheye(tmp_path):
    """The model's module written to tmp_path, imported (it registers itself), then removed again."""
    path = tmp_path / "sine_fisheye.py"
    path.write_text(MODULE)
    spec = importlib.util.spec_from_file_location("sine_fisheye_tmp", path)
    mod = importlib.util.module_from_spec(spec)
    assert "test_sine_fisheye" not in lens.MODELS
    try:
        sys.modules[spec.name] = mod
        spec.loader.exec_module(mod)
        yield mod.SineFisheye
    finally:
        lens.unregister("test_sine_fisheye")
        sys.modules.pop(spec.name, None)
    assert "test_sine_fisheye" not in lens.MODELS


def test_new_model_end_to_end(sine_fisheye, tmp_path):
    cls = sine_fisheye
    assert lens.get_model("test_sine_fisheye") is cls
    with pytest.raises(lens.LensSpecError, match="already registered"):
        lens.register(type("Other", (cls,), {}))
    # JSON: from_dict and a file
    true = lens.preset("test_sine_fisheye", (512, 512), 185.0, principal_point=(257.3, 253.9))
    spec = json.loads(json.dumps(true.to_dict()))
    assert spec["model"] == "test_sine_fisheye" and list(spec["params"]) == ["f", "a"]
    assert lens.from_dict(spec) == true
    lens.save(true, tmp_path / "sine.json")
    assert lens.load(tmp_path / "sine.json") == true
    # project / unproject round trip over the FOV
    rng = np.random.default_rng(3)
    z = rng.uniform(math.cos(true.theta_max), 1.0, 5000)
    ph = rng.uniform(0, 2 * math.pi, 5000)
    d = np.stack([np.sqrt(1 - z * z) * np.cos(ph), np.sqrt(1 - z * z) * np.sin(ph), z], 1)
    px, ok = true.project(d)
    d2, ok2 = true.unproject(px)
    assert ok.all() and ok2.all()
    assert np.max(np.linalg.norm(d2 - d, axis=1)) < 1e-12
    # its Jacobians come from RadialLens (g, dg, dg_dparams): against difference quotients
    _, _, Jp, _ = true.project_jacobian(d[:200])
    for k, h in (("f", 1e-5), ("a", 1e-7)):
        hi, lo = true.with_params(**{k: true.params[k] + h}), true.with_params(**{k: true.params[k] - h})
        fd = (hi.project(d[:200])[0] - lo.project(d[:200])[0]) / (2 * h)
        assert np.max(np.abs(Jp[:, :, list(true.params).index(k)] - fd)) < 1e-6 * np.max(np.abs(fd))
    # RadialLens's difference-quotient default of dg_dparams agrees with the analytic one
    th = np.linspace(0.0, true.theta_max, 50)
    np.testing.assert_allclose(lens.RadialLens.dg_dparams(true, th), true.dg_dparams(th), rtol=0, atol=1e-8)
    # the monotonicity limit: r grows while a theta < 90 deg
    with pytest.raises(lens.LensSpecError, match="not monotonic"):
        cls((512, 512), None, 2 * math.degrees(math.pi / 2 / 0.99) + 1.0, f=100.0, a=0.99)
    # recovered by the great-circle fit (Manhattan, centre refined) from noise-free oracle curves
    cs = from_truth(synthetic_room(true))
    r = fit_curves(cs, "test_sine_fisheye", manhattan=True, refine_centre=True, max_points_per_curve=60)
    assert r.diagnostics["converged"], r.diagnostics["reason"]
    est = r.lens
    assert type(est) is cls
    err = angular_error(true, est)["mean"]
    print(f"recovered f {est.f:.4f} (true {true.f:.4f}), a {est.a:.6f} (true {true.a}), "
          f"centre error {math.dist(est.principal_point, true.principal_point):.2e} px, mean error {err:.2e} arcmin")
    assert est.a == pytest.approx(true.a, abs=1e-4)
    assert est.f == pytest.approx(true.f, rel=1e-4)
    assert math.dist(est.principal_point, true.principal_point) < 0.05
    assert err < 0.05
