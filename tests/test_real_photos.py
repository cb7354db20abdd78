"""Real photographs: scoring against a published calibration, the suite's [real] section, its report table.

The Ladybug photo and its OCamCalib calibration (BSD-3) are in tests/data/real/ladybug; the GPL-2
urban set is only read from ../shared/data/real and its tests skip without it.
"""
import math

import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from core.geometry import euler_rotation, field_angle
from harness.cli import build_parser
from harness.cli import main as cli_main
from harness.cli.calibrate import fov_prior
from harness.runner import tasks
from harness.runner.suite import expand, load_suite
from metrics import accuracy as acc
from metrics.registry import GATED, METRICS, TABLES
from reports.report import summary_text, write_report

from .conftest import DATA, ROOT

LADYBUG = DATA / "real" / "ladybug"
LADYBUG_CAL = LADYBUG / "calib_results_Ladybug_from_JarnoRalli.txt"
OUTCOMES = {"ok", "flagged", "error", "skipped"}


@pytest.fixture(scope="module")
def ladybug():
    return lens.load_ocamcalib(str(LADYBUG_CAL), fov_deg=180.0)


@pytest.fixture(scope="module")
def eqd():
    return lens.preset("equidistant", (512, 512), 185.0)


class Rotated:
    """``base`` seen from a camera turned by ``R``: rays ``R d`` (project and unproject only)."""

    def __init__(self, base, R):
        self.base, self.R = base, np.asarray(R, float)
        self.principal_point = base.principal_point

    def unproject(self, px):
        d, ok = self.base.unproject(px)
        return d @ self.R.T, ok

    def project(self, d):
        return self.base.project(np.asarray(d, float) @ self.R)


# -- the pixel error ---------------------------------------------------------------------------


def test_a_lens_against_itself_scores_zero(eqd, ladybug):
    for m in (eqd, ladybug):
        e = acc.pixel_error(m, m)
        assert e["max"] < 1e-9 and e["coverage"] == 1.0 and e["n"] > 20000 and e["rotation_deg"] < 1e-6
        s = acc.published_score(m, m, circle=m.image_circle())
        assert s["mean_pub_px"] < 1e-9 and s["mean_pub_arcmin"] < 1e-9
        assert s["centre_err_px"] == 0.0 and s["circle_centre_err_px"] == 0.0


def test_focal_scaling_gives_the_predicted_pixel_error(eqd):
    """Equidistant, f -> s f: the pixel at radius r = f theta goes to s r, an error (s - 1) r.

    The grid is uniform in the disc r <= R85 = f * 85 deg, so the mean error is (s - 1) 2/3 R85 and
    the p95 (s - 1) sqrt(0.95) R85 (measured within 2e-4 of both on the 256 grid; tolerance 0.5 %).
    """
    R85 = eqd.f * math.radians(85.0)
    for s in (1.01, 0.97):
        est = eqd.with_params(f=eqd.f * s)
        for align in (True, False):  # the rays differ radially: the best rotation is the identity
            e = acc.pixel_error(eqd, est, align_rotation=align, max_field_deg=85.0)
            assert e["mean"] == pytest.approx(abs(s - 1) * 2 / 3 * R85, rel=5e-3)
            assert e["p95"] == pytest.approx(abs(s - 1) * math.sqrt(0.95) * R85, rel=5e-3)
            assert e["rotation_deg"] < 1e-6
    # the field-angle cut: up to 45 deg the disc, and the error, are half as wide
    e45 = acc.pixel_error(eqd, eqd.with_params(f=eqd.f * 1.01), max_field_deg=45.0)
    assert e45["mean"] == pytest.approx(0.01 * 2 / 3 * eqd.f * math.radians(45.0), rel=5e-3)


def test_a_shifted_centre_is_that_many_pixels_everywhere_unaligned(eqd):
    est = eqd.with_params(principal_point=(eqd.principal_point[0] + 3.0, eqd.principal_point[1] + 4.0))
    e = acc.pixel_error(eqd, est, align_rotation=False)
    assert e["mean"] == pytest.approx(5.0, abs=1e-9) and e["max"] == pytest.approx(5.0, abs=1e-9)
    assert acc.centre_error_px(eqd, est) == pytest.approx(5.0)


def test_a_rotated_copy_scores_zero_after_alignment(ladybug):
    R = euler_rotation("zyx", [2.5, 1.0, -0.5])
    est = Rotated(ladybug, R)
    e = acc.pixel_error(ladybug, est)
    assert e["max"] < 1e-6 and e["coverage"] == 1.0
    assert e["rotation_deg"] == pytest.approx(acc.rotation_angle_deg(R), abs=1e-6)
    raw = acc.pixel_error(ladybug, est, align_rotation=False)
    assert raw["mean"] > 5.0  # measured 21.9 px: the alignment is what removes it


def test_a_rotation_in_the_ocamcalib_affine_part_is_aligned_away(ladybug):
    """A = [[1, -t], [t, 1]] = k R(alpha) (t = tan alpha, k = 1 / cos alpha) with ss'(rho) = ss(k rho) / k
    is the same lens turned by alpha about the axis (the urban file's affine part carries ~2.5 deg)."""
    alpha = math.radians(2.5)
    t, k = math.tan(alpha), 1.0 / math.cos(alpha)
    ss = [a * k ** (i - 1) for i, a in enumerate(ladybug.ss)]
    est = ladybug.with_params(ss=ss, c=1.0, d=-t, e=t)
    s = acc.published_score(ladybug, est)
    assert s["mean_pub_px"] < 1e-6 and s["p95_pub_arcmin"] < 1e-4
    assert s["rotation_pub_deg"] == pytest.approx(2.5, abs=1e-6)
    px = acc.disc_pixels(ladybug, max_field_deg=85.0, in_frame=True)
    raw = acc.pixel_error(ladybug, est, align_rotation=False, max_field_deg=None, pixels=px)
    r = np.hypot(*(px - ladybug.principal_point).T)
    assert raw["mean"] == pytest.approx(np.mean(2 * np.sin(alpha / 2) * r), rel=1e-3)


def test_disc_pixels_cut_at_the_field_angle_and_the_frame(ladybug):
    whole = acc.disc_pixels(ladybug, 256)
    cut = acc.disc_pixels(ladybug, 256, max_field_deg=85.0)
    framed = acc.disc_pixels(ladybug, 256, max_field_deg=85.0, in_frame=True)
    assert len(framed) < len(cut) < len(whole)
    th = np.degrees(field_angle(ladybug.unproject(cut)[0]))
    assert th.max() <= 85.0 and th.max() > 84.0
    w, h = ladybug.image_size
    assert framed[:, 0].min() >= -0.5 and framed[:, 0].max() <= w - 0.5 and framed[:, 1].max() <= h - 0.5


def test_the_published_calibrations_load_covering_170_deg(ladybug, shared_real):
    urban = lens.load_ocamcalib(str(shared_real / "urban_back" / "calib_results_Fisheye2_toolboxdir.txt"),
                                fov_deg=180.0)
    for m in (ladybug, urban):
        assert m.fov_deg == 180.0
        assert acc.pixel_error(m, m)["n"] > 20000


def test_real_metrics_are_registered_and_not_gated():
    for name in TABLES["real"]:
        assert name in METRICS and METRICS[name].unit
    assert "real" not in GATED
    assert not [t for t in expand(load_suite("ci")) if t["kind"] == "real"]


# -- the suite section -------------------------------------------------------------------------

SUITE = """
name = "real-test"
[[real]]
dir = "tests/data/real/ladybug"
photos = ["Ladybug1.jpg", ["Ladybug1.jpg", "Ladybug1.jpg"]]
calibration = "calib_results_Ladybug_from_JarnoRalli.txt"
solvers = ["paper+manhattan", "paper"]

[[real]]
dir = "../no-such-shared/urban_back"
camera = "urban"
photos = ["imgBack1.jpg"]
calibration = "calib_results_Fisheye2_toolboxdir.txt"
"""


def test_the_real_section_expands_into_tasks(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SUITE)
    ts = expand(load_suite(str(p)))
    assert [(t["photo"], t["solver"], t["group"]) for t in ts] == [
        ("Ladybug1", "paper+manhattan", False), ("Ladybug1", "paper", False),
        ("Ladybug1+Ladybug1", "paper+manhattan", True), ("Ladybug1+Ladybug1", "paper", True),
        ("imgBack1", "paper+manhattan", False)]
    assert ts[0]["photos"] == ["tests/data/real/ladybug/Ladybug1.jpg"] and ts[0]["camera"] == "ladybug"
    assert ts[0]["calibration"] == "tests/data/real/ladybug/calib_results_Ladybug_from_JarnoRalli.txt"
    assert ts[-1]["camera"] == "urban" and ts[-1]["photos"] == ["../no-such-shared/urban_back/imgBack1.jpg"]
    assert all(t["calibration_fov"] == 180.0 and t["max_field_deg"] == 85.0 for t in ts)


@pytest.mark.parametrize("bad,msg", [
    ('photos = []\ncalibration = "c.txt"', "photos must be a non-empty list"),
    ('photos = ["a.jpg", []]\ncalibration = "c.txt"', "each entry is a path"),
    ('photos = ["a.jpg"]', "needs a calibration"),
    ('photos = ["a.jpg"]\ncalibration = "c.txt"\nsolvers = ["nope"]', "unknown 'nope'"),
    ('photos = ["a.jpg"]\ncalibration = "c.txt"\nsize = 64', "unknown key 'size'"),
    ('photos = ["a.jpg"]\ncalibration = "c.txt"\ncalibration_fov = 160.0', "calibration_fov must be"),
])
def test_a_bad_real_section_is_one_usage_error(tmp_path, bad, msg):
    p = tmp_path / "s.toml"
    p.write_text(f'name = "s"\n[real]\n{bad}\n')
    with pytest.raises(UsageError, match=msg):
        load_suite(str(p))


def test_the_default_suite_has_the_real_cases():
    ts = [t for t in expand(load_suite("default")) if t["kind"] == "real"]
    urban = [f"imgBack{k}" for k in range(1, 12)]
    three, eleven = "imgBack1+imgBack5+imgBack9", "+".join(urban)
    # every urban photo and the three of the earlier issues by the command's default (auto); by the
    # target-based baseline a user of the camera would otherwise run, one photo (it needs three boards)
    # and the three; those of the earlier issues by the paper's solver; the camera's whole calibration
    # set as one group; the 190 deg set; Ladybug1 by auto and the paper's solver
    expected = ([(p, "auto") for p in [*urban, three]]
                + [(p, s) for p in ["imgBack1", three] for s in ("opencv_checker", "paper+manhattan")]
                + [(p, "paper+manhattan") for p in ["imgBack5", "imgBack9"]]
                + [(eleven, "auto"), (eleven, "opencv_checker")]
                + [(f"Fisheye190deg{k}", "auto") for k in range(1, 9)]
                + [("+".join(f"Fisheye190deg{k}" for k in range(1, 9)), "opencv_checker")]
                + [("Ladybug1", "auto"), ("Ladybug1", "paper+manhattan")])
    assert [(t["photo"], t["solver"]) for t in ts] == expected
    assert [t["group"] for t in ts] == ["+" in p for p, _ in expected]
    # the urban rows are scored on the published corners too: view v is imgBack{v+1}
    for t in ts[:-11]:
        assert t["corners"].endswith("urban_back/imgBack_corners.csv") and "reference_photo" not in t
        assert t["corner_views"] == [int(p.split("imgBack")[1]) - 1 for p in t["photo"].split("+")]
    # the 190 deg set has no calibration: its corners' refit is the reference (photo 8 has no corners)
    for t in ts[-11:-2]:
        assert t["calibration"] is None and t["reference_photo"].endswith("ocamcalib190/Fisheye190deg1.jpg")
        assert t["corner_views"] == [int(p.split("deg")[1]) - 1 if p != "Fisheye190deg8" else None
                                     for p in t["photo"].split("+")]
    assert "corners" not in ts[-1]


def test_the_corner_keys_are_checked(tmp_path):
    p = tmp_path / "s.toml"
    base = 'name = "s"\n[real]\nphotos = ["a.jpg"]\ncalibration = "c.txt"\n'
    p.write_text(base + 'corner_photos = ["a.jpg"]\n')
    with pytest.raises(UsageError, match="corners must be the path"):
        load_suite(str(p))
    p.write_text(base + 'corners = "c.csv"\n')
    with pytest.raises(UsageError, match="corner_photos must list the photo of each view"):
        load_suite(str(p))
    p.write_text(base + 'corners = "c.csv"\ncorner_photos = ["b.jpg", "a.jpg"]\n')
    (t,) = expand(load_suite(str(p)))
    assert t["corners"] == "c.csv" and t["corner_views"] == [1]


# -- the task ----------------------------------------------------------------------------------


def test_the_task_calibrates_as_the_command_line_does(tmp_path):
    args = build_parser().parse_args(["calibrate", "p.jpg", "--out", "o"])
    fov, tol = fov_prior(args.fov, args.fov_tol)
    cli = {"circle": args.circle, "mode": args.mode, "fov_deg": fov, "fov_tol_deg": tol,
           "nominal_fov_deg": args.start_fov, "min_length_px": args.min_length,
           "max_points_per_curve": args.max_points_per_curve, "refine": args.refine, "seed": args.seed}
    assert tasks.CALIBRATE_DEFAULTS == cli


def _run(cfg):
    metrics, error, _ = tasks.run_task(cfg)
    assert error is None, error
    assert metrics["outcome"] in OUTCOMES
    return metrics


def _cfg(photos, calibration=None, solver="paper+manhattan", group=None):
    calibration = str(LADYBUG_CAL.relative_to(ROOT)) if calibration is None else calibration
    return {"kind": "real", "camera": "ladybug", "photo": "x", "photos": photos,
            "group": len(photos) > 1 if group is None else group, "calibration": calibration,
            "calibration_fov": 180.0, "max_field_deg": 85.0, "solver": solver}


def test_ladybug1_end_to_end_records_the_pipelines_verdict(tmp_path, capsys):
    """Whatever the pipeline returns today on the full-frame Ladybug photo, the record says it:
    a lens within 2 px of the published one, or a flag / an error with its reason, and the exit
    code the command line gives (today: no image circle, exit 2)."""
    m = _run(_cfg(["tests/data/real/ladybug/Ladybug1.jpg"]))
    assert m["n_photos"] == 1 and isinstance(m["flags"], list)
    assert m["exit_status"] == {"ok": 0, "flagged": 3, "error": 2}[m["outcome"]]
    assert not (m["outcome"] == "ok" and m["mean_pub_px"] > 2)
    if m["outcome"] != "ok":
        assert isinstance(m["reason"], str) and m["reason"] and "\n" not in m["reason"]
    if m["outcome"] in ("ok", "flagged"):
        assert m["n_curves"] >= 3 and isinstance(m["families"], dict)
        for k in ("circle_centre_err_px", "mean_pub_arcmin", "p95_pub_arcmin", "mean_pub_px", "p95_pub_px"):
            assert isinstance(m[k], float) and m[k] >= 0
        assert m["p95_pub_px"] >= m["mean_pub_px"]
    capsys.readouterr()
    rc = cli_main(["calibrate", str(LADYBUG / "Ladybug1.jpg"), "--out", str(tmp_path / "cal"), "--no-correct"])
    err = capsys.readouterr().err.strip()
    assert rc == m["exit_status"]
    if m["outcome"] == "error":
        assert err == f"error: {m['reason']}"


def test_absent_photos_are_skipped_and_a_group_is_one_calibration():
    m = _run(_cfg(["../no-such-shared/urban_back/imgBack1.jpg"]))
    assert m["outcome"] == "skipped" and m["exit_status"] is None
    assert m["reason"] == "absent: ../no-such-shared/urban_back/imgBack1.jpg"
    m = _run(_cfg(["tests/data/real/ladybug/Ladybug1.jpg"], calibration="../no-such-shared/calib.txt"))
    assert m["outcome"] == "skipped" and "calib.txt" in m["reason"]
    photo = "tests/data/real/ladybug/Ladybug1.jpg"
    one, two = _run(_cfg([photo])), _run(_cfg([photo, photo]))
    assert two["n_photos"] == 2 and two["outcome"] in OUTCOMES
    # the same photo twice: twice the curves, one lens from all of them
    if one["outcome"] in ("ok", "flagged"):
        assert two["n_curves"] == 2 * one["n_curves"]


def test_urban_imgback1_is_no_silent_failure(shared_real):
    p = shared_real / "urban_back"
    m = _run(_cfg([str(p / "imgBack1.jpg")], calibration=str(p / "calib_results_Fisheye2_toolboxdir.txt")))
    if m["outcome"] in ("ok", "flagged"):
        assert m["circle_centre_err_px"] < 4.0  # measured 3.1 px: the rim's foot (issue 13's bar: 4 px)
    assert not (m["outcome"] == "ok" and m["mean_pub_px"] > 2)


@pytest.mark.slow
def test_the_urban_group_is_calibrated_by_the_family_that_predicts_the_held_out_photos(shared_real):
    """The three urban photos together, ``auto``: the nine-parameter polynomial fits their lines best
    (0.307 px rms) but predicts each photo left out worst; the family that predicts them best is kept."""
    p = shared_real / "urban_back"
    m = _run(_cfg([str(p / f"imgBack{k}.jpg") for k in (1, 5, 9)], solver="auto",
                  calibration=str(p / "calib_results_Fisheye2_toolboxdir.txt")))
    assert m["n_photos"] == 3 and m["outcome"] in ("ok", "flagged")
    # measured: ucm+manhattan, held-out objective 161 against KB 199 (z 9.1), equisolid 245 (z 10.2),
    # paper 296 (z 11.5); 1.01 px / 20.0 arcmin against the published calibration (paper, chosen by the
    # criterion before: 1.60 px / 30.3 arcmin), stated 2-sigma 2.87 px (flagged)
    assert m["chosen_solver"] != "paper+manhattan"
    assert m["mean_pub_px"] < 1.2 and m["mean_pub_px"] < m["observability"]["uncertainty_px_2sigma"]


# -- the report --------------------------------------------------------------------------------


def _records():
    ok = {"kind": "real", "status": "ok", "hash": "a", "camera": "urban", "photo": "imgBack1",
          "solver": "paper+manhattan", "outcome": "ok", "exit_status": 0, "reason": None,
          "circle_centre_err_px": 1.3149, "mean_pub_arcmin": 315.08, "p95_pub_arcmin": 550.83,
          "mean_pub_px": 20.632, "p95_pub_px": 35.506, "stated_2sigma_px": 4.3, "rim_theta_deg": 82.5,
          "rim_theta_sigma_deg": 0.75,
          "chosen_solver": "paper+manhattan", "n_curves": 45, "n_families": 4, "residual_rms_arcmin": 10.656}
    err = {"kind": "real", "status": "ok", "hash": "b", "camera": "ladybug", "photo": "Ladybug1",
           "solver": "paper+manhattan", "outcome": "error", "exit_status": 2,
           "reason": "no image circle found | pass --circle"}
    skip = {"kind": "real", "status": "ok", "hash": "c", "camera": "urban", "photo": "imgBack5",
            "solver": "paper+manhattan", "outcome": "skipped", "exit_status": None, "reason": "absent: x.jpg"}
    crash = {"kind": "real", "status": "failed", "hash": "d", "camera": "urban", "photo": "imgBack9",
             "solver": "paper", "error": "RuntimeError: boom"}
    return [ok, err, skip, crash]


def test_the_report_shows_the_real_photographs_table(tmp_path):
    paths = write_report(_records(), str(tmp_path), figures=False)
    with open(paths["md"], encoding="utf-8") as fh:
        md = fh.read()
    assert "## Real photographs" in md
    table = md.split("## Real photographs")[1]
    row = ("| urban | imgBack1 | paper+manhattan | ok | 1.31 | 315 | 551 | 20.6 | 35.5 | 4.3 | 82.5 | 0.75 | "
           "paper+manhattan | 45 | 4 | 10.7 |")
    assert row in table
    # the error (20.6 px) beyond the stated 2 sigma (4.3 px), the error row not counted
    assert ("Coverage: the stated 2σ covers the mean px error on 0 of 1 real photos (0 %; below the goal of "
            "90 %); not covered: urban imgBack1 paper+manhattan (20.6 px > 4.3); 1 without a lens") in table
    assert "| ladybug | Ladybug1 | paper+manhattan | error (exit 2): no image circle found \\| pass --circle |" in table
    assert "| skipped: absent: x.jpg |" in table and "| task failed: RuntimeError: boom |" in table
    assert "mean px vs published" in table and "rim θ σ °" in table
    with open(paths["html"], encoding="utf-8") as fh:
        html = fh.read()
    assert "<summary>Real photographs</summary>" in html and "error (exit 2): no image circle found | pass --circle" in html
    txt = summary_text(_records())
    assert "== Real photographs ==" in txt and "20.6" in txt


def test_the_corner_columns_appear_with_rows_scored_on_corners(tmp_path):
    recs = _records()
    recs[0] = {**recs[0], "mean_ref_px": 1.5, "board_rms_px": 0.44, "board_rms_published_px": 0.39}
    with open(write_report(recs, str(tmp_path), figures=False)["md"], encoding="utf-8") as fh:
        table = fh.read().split("## Real photographs")[1]
    assert "mean px vs corner refit" in table and "board rms px (published)" in table
    assert "| 1.5 | 0.44 | 0.39 |" in table
