"""Analytic scale-sweep cases for the tests: exact procedural ground truth, no Mitsuba.

A :class:`correction.synthetic.ProceduralScene` is rendered by box-filtered
stratified supersampling (``correction.synthetic``) — the fisheye through
``lens.unproject`` and each reference view through ``view.rays_at`` with the
same OpenCV pixel-centre convention — so fisheye and reference are exact
images of the same scene.  Camera motion rotates the scene by a fixed small
angle per frame.
"""
import math

import numpy as np

from core import lens as _lens
from correction import centre_magnification
from correction.synthetic import ProceduralScene, render_fisheye, render_view
from harness.runner.sweep import PAN_STEPS, SweepCase
from solvers import oracle, registry


def auto_spp_side(scale, fine=4, lo=2, hi=16) -> int:
    """Samples per side for a reference at ``scale``: ``fine`` per fisheye pixel, clipped."""
    return int(min(hi, max(lo, math.ceil(fine / max(scale, 1e-6)))))


def analytic_case(name, lens, scene: ProceduralScene, *, spp_fisheye=4, n_frames=6, step_px=0.1,
                  axis="y", pan_frames=0, pan_step_px=0.01, recovered=None, view_kind="perspective",
                  view_kwargs=None, ref_fine=4, flicker_steps=PAN_STEPS, oracle=True) -> SweepCase:
    """A :class:`SweepCase` with exact procedural ground truth.

    The camera motion turns the scene about ``axis`` by ``step_px / f`` rad
    per frame (``f`` = fisheye px per radian at the centre: ``step_px``
    fisheye pixels at the centre); the pan turns the view by ``pan_step_px``
    fisheye pixels per frame.  References are supersampled with
    :func:`auto_spp_side` of the view's centre scale (``ref_fine`` samples
    per fisheye pixel).  ``flicker_steps`` and ``oracle`` go to the case
    (the sub-pixel flicker pan and the oracle scores; 0 / False: off).
    """
    f = lens.pixels_per_radian()
    step = step_px / f
    frames = [scene.rotated(axis, t * step) for t in range(n_frames)] if n_frames >= 2 else []

    def spp(view):
        return auto_spp_side(centre_magnification(lens, view), fine=ref_fine)

    def reference(view):
        return render_view(scene, view, spp(view))

    def reference_sequence(view):
        s = spp(view)
        return np.stack([render_view(sc, view, s) for sc in frames])

    seq = np.stack([render_fisheye(sc, lens, spp_fisheye)[0] for sc in frames]) if frames else None
    return SweepCase(name=name, lens=lens, image=render_fisheye(scene, lens, spp_fisheye)[0], reference=reference,
                     sequence=seq, reference_sequence=reference_sequence if frames else None,
                     recovered=dict(recovered or {}), view_kind=view_kind,
                     view_kwargs=dict(view_kwargs or {"fov_deg": 90.0}), pan_frames=int(pan_frames),
                     pan_step_deg=math.degrees(pan_step_px / f), flicker_steps=int(flicker_steps), oracle=bool(oracle),
                     meta={"scene": scene.kind, "lens_model": lens.name})


def recover_lenses(lens, solvers=("paper", "paper+manhattan"), sigma_px=0.1, seed=0) -> dict:
    """``{solver: recovered lens}`` from oracle line images of a synthetic room seen by ``lens``.

    The curves are ``solvers.oracle.synthetic_room(lens)`` with Gaussian
    noise ``sigma_px`` (``from_truth``, seeded by ``seed``); each solver runs
    through ``solvers.registry.solve``.  A solver that yields no lens is left
    out; its diagnostics reason is returned under ``"_failed"``.
    """
    curves = oracle.from_truth(oracle.synthetic_room(lens), sigma_px=sigma_px, seed=seed)
    out, failed = {}, {}
    for name in solvers:
        res = registry.solve(name, curves=curves)
        if res.lens is None:
            failed[name] = str(res.diagnostics.get("reason", "no lens"))
        else:
            out[name] = res.lens
    if failed:
        out["_failed"] = failed
    return out


def default_cases(models=("equidistant", "equisolid"), size=192, n_frames=6, pan_frames=6, recover=True,
                  solvers=("paper", "paper+manhattan"), sigma_px=0.1, seed=0) -> list[SweepCase]:
    """The issue's analytic sweep cases: each lens model x (zone plate, checkered room).

    ``size`` x ``size`` fisheye (185 deg presets), camera motion of 0.1
    fisheye px per frame, a view pan of 0.01 px per frame, and (``recover``)
    the lenses recovered by ``solvers`` (:func:`recover_lenses`: the paper's
    exact solver and the well-posed extension) for each true lens.
    """
    cases = []
    for model in models:
        lens = _lens.preset(model, image_size=(size, size))
        rec = recover_lenses(lens, solvers, sigma_px, seed) if recover else {}
        for scene in (ProceduralScene("zoneplate", k=20).posed(), ProceduralScene("checker", period=0.1).posed()):
            cases.append(analytic_case(f"{model}/{scene.kind}", lens, scene, n_frames=n_frames, step_px=0.1,
                                       pan_frames=pan_frames, pan_step_px=0.01, recovered=rec))
    return cases
