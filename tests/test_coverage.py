"""Coverage (issue 23, item 5): how often the stated 2-sigma covers the measured error, counted per kind
of photo row and said in the report."""
from reports import tables
from reports.report import summary_text


def _rec(photo, err, s2, outcome="flagged", kind="real", old=False):
    r = {"kind": kind, "status": "ok", "hash": photo, "camera": "urban", "photo": photo, "solver": "auto",
         "outcome": outcome, "exit_status": 3 if outcome == "flagged" else 0, "mean_pub_px": err}
    if old:  # a record written before the column: the observability dict holds the figure
        r["observability"] = {"uncertainty_px_2sigma": s2}
    else:
        r["stated_2sigma_px"] = s2
    return r


def test_coverage_counts_the_rows_whose_stated_2sigma_holds_their_error():
    recs = [_rec("imgBack1", 2.571, 4.31), _rec("imgBack5", 7.915, 7.44), _rec("imgBack9", 4.000, 3.76, old=True),
            _rec("group", 1.0, 2.8, outcome="ok"),
            {"kind": "real", "status": "ok", "hash": "e", "camera": "ladybug", "photo": "Ladybug1", "solver": "auto",
             "outcome": "error", "exit_status": 2, "mean_pub_px": None},
            {"kind": "real", "status": "ok", "hash": "s", "photo": "absent", "outcome": "skipped"},
            _rec("render", 0.1, 0.05, kind="realistic")]
    c = tables.coverage(recs, "real")
    assert (c["covered"], c["n"], c["no_lens"]) == (2, 4, 1) and c["share"] == 0.5
    assert [m[0] for m in c["missed"]] == ["urban imgBack5 auto", "urban imgBack9 auto"]
    line = tables.coverage_line(recs, "real")
    assert "on 2 of 4 real photos (50 %; below the goal of 90 %)" in line
    assert "imgBack5 auto (7.92 px > 7.44)" in line and "1 without a lens" in line
    z = tables.coverage(recs, "realistic")
    assert (z["covered"], z["n"]) == (0, 1)
    assert tables.coverage_line([r for r in recs if r["kind"] == "circle"], "real") is None


def test_the_text_report_says_the_coverage_under_the_photo_table():
    recs = [_rec("imgBack1", 2.571, 4.31), _rec("imgBack5", 7.915, 7.44)]
    txt = summary_text(recs)
    assert "Coverage: the stated 2σ covers the mean px error on 1 of 2 real photos" in txt
    assert "stated 2σ px" in txt  # the column beside the error
