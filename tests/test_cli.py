"""The command line prints the model check."""
from __future__ import annotations

import re
import subprocess
import sys

from umdms.cli import main


def test_check_cart_three_arms_prints_structure_configuration_and_poles(capsys):
    assert main(["check", "cart-three-arms"]) == 0
    out = capsys.readouterr().out
    assert "r = 16, constraints m = 12, inputs s = 3" in out
    assert "degrees of freedom r - rank B = 4" in out
    assert re.search(r"alpha1 = 114\.2952 deg, alpha2 = -138\.5904 deg, beta = 0\.0000 deg", out)
    poles = [float(p) for p in re.search(r"poles \(rad/s\): (\S+), (\S+)", out).groups()]
    assert abs(poles[0] + 24.7932) < 1e-3 and abs(poles[1] - 28.3017) < 1e-3


def test_module_entry_point_rejects_an_unknown_example():
    proc = subprocess.run([sys.executable, "-m", "umdms", "check", "no-such-model"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr


def test_solve_writes_npz_json_and_plots(tmp_path, capsys):
    import json

    import umdms

    out = tmp_path / "run"
    assert main(["solve", "cart-three-arms", "--N", "40", "--M", "5", "--threads", "2", "--out", str(out),
                 "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "status: success" in text and "output error on the solve's own grid: nodes" in text and "max |beta|" in text
    assert "true tracking error (the inputs replayed open loop" in text
    names = sorted(p.name for p in out.iterdir())
    assert names == ["inputs.png", "output_error.png", "phase.png", "solution.npz", "summary.json", "summary.png",
                     "tracking_error.png"]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    sol = umdms.load(out / "solution.npz")
    assert summary["iterations"] == sol.iterations and summary["success"] is True
    assert summary["settings"]["N"] == 40 and summary["settings"]["nlp_solver"] == "sqp"
    assert "(SQP 0: Optimal solution found.)" in text
    # the verify report, as Solution.verify gives it for the loaded solution and the benchmark's y_d
    again = sol.verify(umdms.examples.cart_three_arms_problem().trajectory)
    assert summary["verify"]["tracking_error"] == again.tracking_error > 10 * summary["output_error_dense_max"]


def test_solve_to_an_accuracy(tmp_path, capsys):
    assert main(["solve", "cart-three-arms", "--N", "40", "--accuracy", "2e-5", "--out", str(tmp_path),
                 "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "accuracy 2.00e-05 m met: M = 5:" in text
    import json
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["accuracy"]["met"] and summary["verify"]["tracking_error"] <= 2e-5


def test_solve_with_radau(tmp_path, capsys):
    """--integrator radau-iia --M 1: the benchmark's true tracking error below 2e-6 m (measured 9.2e-7),
    in the summary with the scheme that produced it."""
    assert main(["solve", "cart-three-arms", "--integrator", "radau-iia", "--M", "1", "--out", str(tmp_path),
                 "--quiet"]) == 0
    import json
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["integrator"] == "radau-iia" and summary["verify"]["tracking_error"] < 2e-6
    assert "true tracking error" in capsys.readouterr().out


def test_solve_with_ipopt_on_request(tmp_path, capsys):
    assert main(["solve", "cart-three-arms", "--N", "20", "--nlp-solver", "ipopt", "--out", str(tmp_path),
                 "--quiet"]) == 0
    assert "(Ipopt 0: Optimal solution found.)" in capsys.readouterr().out


def test_solve_rejects_bad_arguments(capsys, monkeypatch, tmp_path):
    import pytest

    import umdms.shooting

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["solve", "cart-three-arms", "--N", "0", "--quiet"])
    assert info.value.code == 2
    assert "--N must be >= 1" in capsys.readouterr().err  # the flag, not solve_dms's argument name
    assert not (tmp_path / "umdms-out").exists()  # no output folder for a call that fails anyway
    def no_solve(*args, **kwargs):
        raise AssertionError("the solve ran before the output folder was checked")

    monkeypatch.setattr(umdms.shooting, "solve_dms", no_solve)
    with pytest.raises(SystemExit) as info:
        main(["solve", "cart-three-arms", "--out", "/proc/umdms-out", "--quiet"])
    assert info.value.code == 2 and "--out /proc/umdms-out: cannot create the folder" in capsys.readouterr().err
