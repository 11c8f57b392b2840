from __future__ import annotations

from typing import Any

from records_support import make_record

from harvest_plan.bench.records import RunRecord
from harvest_plan.bench.report_table import TABLE_FOOTER, format_table


def _rec(**kw: Any) -> RunRecord:
    return make_record(**{"min_clearance_m": 0.02, **kw})


def test_row_labels_name_the_statistics_and_the_footer_explains_pathplan() -> None:
    recs = [_rec(seed=s, path_plan_s=0.01 * (s + 1)) for s in range(20)]
    text = format_table(recs)
    rows = {ln.split("|")[2].strip() for ln in text.splitlines() if ln.startswith("|")}
    assert {
        "PathPlan [s] median / p95",
        "Harvest [s] median / p95",
        "Sum [s] median / p95",
        "clearance [mm] median / p5",
        "solved / runs",
    } <= rows
    # median 0.105, p95 0.1905 of 0.01 .. 0.20: the cell is in the order the label says.
    pp = next(ln for ln in text.splitlines() if "PathPlan [s]" in ln)
    assert pp.split("|")[3].strip() == "0.105 / 0.191"
    assert text.endswith(TABLE_FOOTER)
    assert "planning + simplification" in TABLE_FOOTER.replace(
        "solve call + path simplification", "planning + simplification"
    )
    assert "`time` is the solve call only" in TABLE_FOOTER
    assert not format_table(recs, footer=False).endswith(TABLE_FOOTER)
