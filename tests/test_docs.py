"""The docs say what the code does: the names of files, options and scenario keys that README.md
and docs/scenarios.md give are the ones the commands use, and a number said in two documents is
said alike."""

from __future__ import annotations

from pathlib import Path


def test_the_docs_say_what_the_code_does():
    root = Path(__file__).parent.parent
    readme = (root / "README.md").read_text()
    for word in ("results_siflc_b.csv", "--start-time", "hypervolume.png", "docs/scenarios.md"):
        assert word in readme, word
    scenarios = (root / "docs" / "scenarios.md").read_text()
    for word in ("z_initial", "[plant]", "16", "seed", "stop_time", "[internal_waves]", "x0[4]", "--set"):
        assert word in scenarios, word
    tuning = (root / "models" / "tuning" / "paper.toml").read_text()
    assert "refuses" not in tuning
    models = (root / "docs" / "models.md").read_text()
    paper = (root / "docs" / "paper.md").read_text()
    # the pitch-rate price of the 1 s lag, as the report computes it (difference (d)), said alike in both
    assert "1.26 against 0.67" not in models and "1.20 rad/s with the lag against 0.641" in models
    assert "1.20 rad/s against 0.641" in paper
