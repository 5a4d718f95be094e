"""validate: the report, metrics.json and figures, from the quick tier's cached runs."""
import json

from activerod.comparisons.report import validate


def test_validate_writes_report_metrics_and_figures(quick, quick_cache_dir, tmp_path, capsys):
    out = tmp_path / "report"
    rc = validate(quick=True, out=str(out), jobs=1, cases=["spiral-passive", "serpentine"],
                  cache_dir=str(quick_cache_dir))
    assert rc == 0, capsys.readouterr().out
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["schema"] == 1 and doc["tier"] == "quick" and doc["passed"] is True
    assert set(doc["cases"]) == {"spiral-passive", "serpentine"}
    sp = doc["cases"]["spiral-passive"]
    assert sp["continuum"]["passed"] and sp["continuum"]["residuals"]["exit_speed_vs_V"] < 1e-5
    assert sp["studies"]["pymunk"]["layouts"]["end-corrected"]["links"] == [8, 16, 32]
    assert any("serpentine" in f for f in doc["findings"])
    for v in ("mujoco", "pymunk", "numpy", "activerod_code"):
        assert doc["versions"][v]
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 6      # figures embedded: self-contained
    assert "FINDING HOLDS" in html and "Summary" in html
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "spiral-passive-pymunk-convergence.png" in pngs and "serpentine-continuum.png" in pngs
    assert all((out / p).stat().st_size > 5000 for p in pngs)


def test_second_validate_reuses_everything(quick, quick_cache_dir, tmp_path, capsys):
    out = tmp_path / "r2"
    validate(quick=True, out=str(out), jobs=1, cases=["spiral-passive"], cache_dir=str(quick_cache_dir))
    first = (out / "metrics.json").read_text()
    validate(quick=True, out=str(out), jobs=1, cases=["spiral-passive"], cache_dir=str(quick_cache_dir))
    printed = capsys.readouterr().out
    assert "CPU by engine (new runs): \n" in printed or printed.rstrip().endswith("(new runs):")
    a, b = json.loads(first), json.loads((out / "metrics.json").read_text())
    assert a["cases"] == b["cases"]
