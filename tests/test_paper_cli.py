"""`quaderr verify-paper` and `quaderr reproduce` end to end (one run each)."""

import json

import pytest

from quaderr.cli import main


def test_verify_paper_json(capsys):
    assert main(["verify-paper", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["pass_threshold_deg"] == 1e-8
    verdicts = {e["id"]: e["verdict"] for e in payload["equations"]}
    assert len(verdicts) == 20
    assert verdicts["13"] == "PASS"
    assert verdicts["23b"] == "FAIL"
    assert all(e["corrected"] is None or e["corrected"]["passed"] for e in payload["equations"])
    assert {c["group"] for c in payload["sse_claims"]} == {
        "parameters of eqs. (1)-(2)", "parameters of eqs. (3)-(4)"}
    recovered = {c["course"]: c["recovered"] for c in payload["courses"]}
    named = {c["course"] for c in payload["courses"] if c["paper_family"] != "(not named)"}
    assert named
    assert all(recovered[c] == "yes" for c in named)
    # where the paper names no family there is nothing to recover: no verdict is printed
    assert all(recovered[c] == "n/a" for c in set(recovered) - named)


@pytest.mark.parametrize("value", ["0", "-2"])
def test_verify_paper_rejects_bad_n_terms(capsys, value):
    assert main(["verify-paper", "--n-terms", value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"--n-terms must be an integer >= 1, got {value}" in err


def test_reproduce_writes_everything_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "repro"
    assert main(["reproduce", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    for n in range(1, 8):
        assert {f"figure{n}.png", f"figure{n}.csv"} <= names
    assert {"report.md", "report.html", "verification.json"} <= names
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 7
    assert "src='http" not in html
    md = (out / "report.md").read_text()
    assert "## Errata" in md
    assert "(23), |A0/A1| <= sqrt(2)/2" in md
    assert (out / "figure2.csv").read_text().startswith("panel,curve,role,x,y")
    capsys.readouterr()
    assert main(["reproduce", "--out", str(out)]) == 2
    assert "not empty; pass --force" in capsys.readouterr().err
    target = tmp_path / "file.txt"
    target.write_text("x")
    assert main(["reproduce", "--out", str(target)]) == 2
    assert target.read_text() == "x"


def test_force_allows_a_non_empty_folder(tmp_path):
    from quaderr.cli._app import CliError
    from quaderr.cli.paper_cmd import _prepare_out

    (tmp_path / "old.txt").write_text("x")
    with pytest.raises(CliError, match="not empty"):
        _prepare_out(tmp_path, force=False)
    assert _prepare_out(tmp_path, force=True) == tmp_path
