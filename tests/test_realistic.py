"""Renders scored as photographs (issue 11): the suite's ``[conditions]`` and ``[[realistic]]`` sections,
the task that runs the command's pipeline on a render with effects, and the renders-vs-real tables."""
import pytest

from core.errors import UsageError
from harness.runner import suite as S
from harness.runner import tasks
from reports import figures, tables

SUITE = """
name = "r"
[render]
size = 256
spp = 4
[conditions]
"blur-1" = {blur = [0.5, 1.5]}
"jpeg-2" = {jpeg = 50}
all = {housing = "grey", rim_width = 8.0, blur = 1.0, jpeg = 80}
[[realistic]]
scenes = ["room"]
lenses = ["equisolid"]
poses = ["default", "axis"]
conditions = ["clean", "blur-1", "jpeg-2", "all"]
solvers = ["auto", "paper+manhattan"]
"""


def _load(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return S.load_suite(str(p))


def test_conditions_expand_over_poses_and_solvers(tmp_path):
    ts = S.expand(_load(tmp_path, SUITE))
    assert len(ts) == 1 * 1 * 2 * 4 * 2
    by = {(t["pose"], t["condition"], t["solver"]): t for t in ts}
    clean = by[("default", "clean", "auto")]
    assert clean["kind"] == "realistic" and not (set(clean) & set(S._effects.KEYS))   # clean: no effect at all
    assert by[("axis", "blur-1", "auto")]["blur"] == [0.5, 1.5]
    a = by[("default", "all", "paper+manhattan")]
    assert (a["housing"], a["rim_width"], a["jpeg"]) == ("grey", 8.0, 80) and a["max_field_deg"] == 85.0


@pytest.mark.parametrize("edit,msg", [
    (("conditions = [\"clean\", \"blur-1\", \"jpeg-2\", \"all\"]", "conditions = [\"fog\"]"),
     "conditions: unknown 'fog'"),
    (("jpeg = 50", "jpeg = 500"), "[conditions] jpeg-2: jpeg quality"),
    (("poses = [\"default\", \"axis\"]", "poses = [\"upside\"]"), "poses (scene room): unknown 'upside'"),
    (("solvers = [\"auto\", \"paper+manhattan\"]", "solvers = [\"magic\"]"), "solvers: unknown 'magic'"),
])
def test_bad_realistic_sections_are_usage_errors(tmp_path, edit, msg):
    with pytest.raises(UsageError) as e:
        _load(tmp_path, SUITE.replace(*edit))
    assert msg in str(e.value)


def test_conditions_must_be_a_table(tmp_path):
    with pytest.raises(UsageError, match=r"\[conditions\] must be a table"):
        _load(tmp_path, 'name = "r"\nconditions = 3\n')
    with pytest.raises(UsageError, match=r"\[conditions\] fog must be a table of effects"):
        _load(tmp_path, 'name = "r"\n[conditions]\nfog = 3\n')


def _rec(kind, solver, px, outcome="ok", condition=None):
    r = {"kind": kind, "status": "ok", "solver": solver, "outcome": outcome, "mean_pub_px": px}
    if condition:
        r["condition"] = condition
    return r


def test_renders_vs_real_medians_counts_rank_and_ratio():
    recs = [
        _rec("realistic", "a", 0.1, condition="clean"), _rec("realistic", "b", 0.2, condition="clean"),
        _rec("realistic", "c", 0.3, condition="clean"),
        _rec("realistic", "a", 3.0, "flagged", "all"), _rec("realistic", "a", 5.0, "flagged", "all"),
        _rec("realistic", "b", 1.0, condition="all"), _rec("realistic", "c", 2.0, condition="all"),
        _rec("realistic", "c", None, "error", "all"),
        _rec("real", "a", 8.0, "flagged"), _rec("real", "b", 2.0), _rec("real", "c", 4.0),
        _rec("real", "c", None, "skipped"), _rec("real", "zzz", 1.0),
    ]
    rows, solvers, comp = tables.renders_vs_real(recs)
    assert solvers == ["a", "b", "c"]                           # zzz has no render: left out
    assert [r["condition"] for r in rows] == ["clean", "all", tables.REAL_ROW]
    allrow = rows[1]
    assert allrow["a"] == "4 (2f 0e /2)" and allrow["c"] == "2 (0f 1e /2)"
    assert rows[2]["c"] == "4 (0f 0e /1)"                       # the skipped photo did not run
    c = {x["condition"]: x for x in comp}
    # clean ranks a < b < c, real a > c > b: rho = -0.5; "all" ranks a > c > b as real does: rho = 1
    assert c["clean"]["rho"] == pytest.approx(-0.5) and c["all"]["rho"] == pytest.approx(1.0)
    assert c["all"]["ratio"] == pytest.approx(2.0)              # median of 8/4, 2/1, 4/2
    assert c["clean"]["ratio"] == pytest.approx(13.3333, rel=1e-4)   # median of 80, 10, 13.33


def test_condition_names_give_the_strength_axis():
    assert figures.condition_strength("clean") == ("clean", 0)
    assert figures.condition_strength("blur-2") == ("blur", 2)
    assert figures.condition_strength("shot-noise-1") == ("shot-noise", 1)
    assert figures.condition_strength("all") is None


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """The task on an equisolid room by auto: clean at 384^2 and 256^2, and with every effect at 384^2."""
    base = {"kind": "realistic", "scene": "room", "lens": "equisolid", "pose": "default", "size": 384, "spp": 4,
            "seed": 0, "fov": 185.0, "solver": "auto", "max_field_deg": 85.0}
    everything = {"housing": "grey", "rim_width": 8.0, "blur": [0.5, 1.5], "chromatic": 0.003,
                  "shot_noise": True, "read_noise": 3.0, "jpeg": 85}
    out = {}
    for name, eff in (("clean", {}), ("clean256", {"size": 256}), ("all", everything)):
        m, err, _ = tasks.run_task({**base, "condition": name, **eff})
        assert err is None, err
        out[name] = m
    return out


def test_a_clean_render_scored_as_a_photo_is_accurate(ran):
    m = ran["clean"]
    # measured: ok, equisolid chosen, 0.0075 px mean (2-sigma stated 0.52 px), circle centre 0.02 px
    assert m["outcome"] == "ok" and m["mean_pub_px"] < 0.1 and m["circle_centre_err_px"] < 0.5
    assert m["true_circle"][2] == pytest.approx(0.96 * 192, rel=1e-6) and not m["silent_failure"]


def test_families_the_lines_cannot_tell_apart_are_flagged(ran):
    """At 256^2 equidistant fits the room's lines 0.175 px rms, the true equisolid family 0.186 px: the
    chi-square calls that decisive, the lines' own residual does not.  The result must say so."""
    m = ran["clean256"]
    # measured: equidistant chosen, 4.07 px off; flagged, 2-sigma 5.9 px (ucm differs by 4.2 px).
    # Before the rule (chi-square credibility only): exit 0, stated 2-sigma 0.36 px, 4.07 px off.
    assert m["outcome"] == "flagged" or m["mean_pub_px"] <= tasks.SILENT_FAILURE_PX
    if m["outcome"] == "flagged":
        assert m["observability"]["uncertainty_px_2sigma"] >= 0.5 * m["mean_pub_px"]


def test_effects_degrade_the_command_honestly(ran):
    """With every effect the command does worse, and says so: never an unflagged result worse than 2 px."""
    c, a = ran["clean"], ran["all"]
    assert a["outcome"] in ("ok", "flagged", "error")
    if a["outcome"] != "error":
        # measured: flagged, 4.9 px mean, circle centre 1.6 px
        assert a["mean_pub_px"] > 3 * c["mean_pub_px"]
        assert not a["silent_failure"]
        assert a["outcome"] == "flagged" or a["mean_pub_px"] <= tasks.SILENT_FAILURE_PX
