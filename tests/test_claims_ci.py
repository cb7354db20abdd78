"""The paper's flicker claim as F, on the CI suite's correction section (issue 24), end to end.

Runs ``python -m harness run`` on the CI suite's ``[render]`` and
``[correction]`` sections (the true lens only) and checks, in its results:
bilinear's F at 0.25x is at least twice its F at 1x; every antialiased
method's F at 0.25x is at most 0.7 x bilinear's, at a PSNR against the
ground truth no worse than bilinear's; every method whose F at 0.25x is
below the ``oracle`` row's (beyond 2 %) has a PSNR against the truth at
least 1 dB below the oracle's.  Measured (the CI suite, true lens):
bilinear 0.887 at 0.25x, 0.361 at 1x; mipmap 0.532, prefilter 0.569,
aniso 0.510 at 19.4 / 25.5 / 23.1 dB against bilinear's 17.4; the oracle
0.546 at 28.6 dB.
"""
import json
import os
import subprocess
import sys
import tomllib

import pytest

from correction import ANTIALIASED
from harness.runner.suite import suite_path

from .conftest import ROOT



def _toml(d, prefix=""):
    lines = []
    for sec, body in d.items():
        lines.append(f"[{sec}]")
        for k, v in body.items():
            lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join([prefix, *lines]) + "\n"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    with open(suite_path("ci"), "rb") as fh:
        ci = tomllib.load(fh)
    cor = dict(ci["correction"], lens_sources=["true"])
    tmp = tmp_path_factory.mktemp("claims")
    suite = tmp / "claims.toml"
    suite.write_text(_toml({"render": ci["render"], "correction": cor}, 'name = "claims"'))
    out = str(tmp / "out")
    env = dict(os.environ, HARNESS_CACHE_DIR=str(tmp / "cache"))
    r = subprocess.run([sys.executable, "-m", "harness", "run", "--suite", str(suite), "--out", out,
                        "--no-progress", "--no-figures"], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=1500)
    assert r.returncode == 0, r.stderr[-2000:]
    with open(os.path.join(out, "results.json")) as fh:
        recs = json.load(fh)
    recs = recs["records"] if isinstance(recs, dict) else recs
    return {(x["method"], float(x["scale"])): x for x in recs if x.get("kind") == "correction"
            and x.get("status") == "ok"}


def test_bilinear_flickers_more_as_the_output_shrinks(results):
    f1, f4 = results[("bilinear", 1.0)]["flicker"], results[("bilinear", 0.25)]["flicker"]
    assert f4 >= 2 * f1, (f4, f1)


def test_antialiasing_cuts_bilinears_flicker_at_no_cost_in_psnr(results):
    bl = results[("bilinear", 0.25)]
    methods = [m for m in ANTIALIASED if (m, 0.25) in results]
    assert methods
    for m in methods:
        r = results[(m, 0.25)]
        assert r["flicker"] <= 0.7 * bl["flicker"], (m, r["flicker"], bl["flicker"])
        assert r["psnr"] >= bl["psnr"], (m, r["psnr"], bl["psnr"])


def test_the_oracle_row_is_a_floor(results):
    orc = results[("oracle", 0.25)]
    assert orc["flicker_ratio"] == pytest.approx(1.0) and orc["psnr"] > 0
    for (m, s), r in results.items():
        if s == 0.25 and m != "oracle" and r["flicker"] < 0.98 * orc["flicker"]:
            assert r["psnr"] <= orc["psnr"] - 1.0, (m, r["flicker"], orc["flicker"], r["psnr"], orc["psnr"])
