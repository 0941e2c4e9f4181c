"""The README's code runs as written: what a new user copies first must work."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks(section: str) -> list[str]:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"\n## {section}\n")
    end = text.find("\n## ", start + 1)
    body = text[start:end if end > 0 else None].split("\n### ")[0]  # the section's own text, not its subsections
    return [block.split("```")[0] for block in body.split("```python\n")[1:]]


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the snippets write run.npz and plots/ where they run
    return tmp_path


def test_building_a_model_and_solving_its_tip_move(in_tmp):
    blocks = python_blocks("Building a model")
    assert len(blocks) == 2
    scope: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), scope)
    sol, model, umdms = scope["sol"], scope["model"], scope["umdms"]
    poles = umdms.zero_dynamics_poles(model, model.q_ref)
    assert np.allclose(sorted(poles.real), [-5.4249, 5.4249], atol=1e-4) and np.all(poles.imag == 0)
    assert sol.success
    err = sol.output_error()
    assert err["nodes_max"] < 1e-10 and err["dense_max"] < 1e-4
    swing = sol.internal + np.pi / 2  # the arm hangs at theta = -pi/2
    assert max(abs(swing[0]), abs(swing[-1])) < 0.05 * np.abs(swing).max()  # bounded, not diverging


def test_solving_your_own_task(in_tmp):
    (block,) = python_blocks("Solving your own task")
    scope: dict = {}
    exec(compile(block, "README.md", "exec"), scope)
    sol = scope["sol"]
    assert sol.success and sol.output_error()["dense_max"] < 1e-4
    assert (in_tmp / "run.npz").exists() and (in_tmp / "plots" / "summary.png").exists()
