"""The documentation runs as written: every ```python block of README.md and docs/*.md is executed (the
blocks of one ``## `` section share their state, in order) and its results are checked; every shell
command the ```bash blocks name exists and accepts the options shown; the quick start is what CI runs;
every file, figure, test and ``docs/X.md §N`` section the pages or code comments cite exists."""
from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def blocks(page: Path, language: str) -> list[tuple[str, str]]:
    """(its ``## `` section, its text) for every fenced block of ``language`` on the page."""
    text = page.read_text(encoding="utf-8")
    found = []
    for match in FENCE.finditer(text):
        if match.group(1) != language:
            continue
        heading = re.findall(r"^## (.+)$", text[:match.start()], re.MULTILINE)
        found.append((heading[-1] if heading else "", match.group(2)))
    return found


def python_groups() -> dict[tuple[str, str], list[str]]:
    groups: dict[tuple[str, str], list[str]] = {}
    for page in PAGES:
        for section, code in blocks(page, "python"):
            groups.setdefault((page.name, section), []).append(code)
    return groups


def shell_lines() -> list[tuple[str, str]]:
    """(page, command line) for every command of every bash block."""
    lines = []
    for page in PAGES:
        for _, code in blocks(page, "bash"):
            for line in code.splitlines():
                line = line.split(" #")[0].strip()
                if line:
                    lines.append((page.name, line))
    return lines


def commands(prefix: str) -> list[tuple[str, list[str]]]:
    """The commands (split on &&) of the bash blocks whose words start with ``prefix``."""
    found = []
    for page, line in shell_lines():
        for part in line.split("&&"):
            words = shlex.split(part.strip())
            if words[:len(prefix.split())] == prefix.split():
                found.append((page, words))
    return found


# ---------------------------------------------------------------------------------------------- python
def check_solving_your_own_task(scope: dict, tmp: Path) -> None:
    sol, umdms = scope["sol"], scope["umdms"]
    assert sol.success and sol.output_error()["dense_max"] < 1e-4
    assert umdms.load(tmp / "run.npz") == sol
    assert (tmp / "plots" / "summary.png").stat().st_size > 0
    assert np.abs(sol.internal).max() < 0.2  # β of the benchmark's optimum: 0.151 rad


def check_building_a_model(scope: dict, tmp: Path) -> None:
    sol, model, umdms, res, out = scope["sol"], scope["model"], scope["umdms"], scope["res"], scope["out"]
    poles = umdms.zero_dynamics_poles(model, model.q_ref)
    assert np.allclose(sorted(poles.real), [-5.4249, 5.4249], atol=1e-4) and np.all(poles.imag == 0)
    assert sol.success
    err = sol.output_error()
    assert err["nodes_max"] < 1e-10 and err["dense_max"] < 1e-4
    swing = sol.internal + np.pi / 2  # the arm hangs at theta = -pi/2
    assert max(abs(swing[0]), abs(swing[-1])) < 0.05 * np.abs(swing).max()  # bounded, not diverging
    # Unforced and at rest, the hanging pendulum stays where it is.
    assert res.q.shape == (201, model.nq) and np.abs(res.q - model.q_ref).max() < 1e-9
    # The interval map's u1 column against a central difference of the map itself.
    r, s = model.nq, 1
    assert out.jacobian.shape == (2 * r, 2 * r + 2 * s)
    eps = 1e-4
    ends = [umdms.interval_map(model, model.q_ref, np.zeros(r), [0.0], [1.0 + d], t0=0.0, h=0.005, M=5)
            for d in (eps, -eps)]
    fd = np.concatenate([ends[0].q_end - ends[1].q_end, ends[0].v_end - ends[1].v_end]) / (2 * eps)
    column = out.jacobian[:, 2 * r + s]
    assert np.abs(column).max() > 1e-6 and np.allclose(column, fd, rtol=0, atol=1e-6 * np.abs(column).max() + 1e-9)
    # The flexible arm: the frequencies and the pole the README quotes.
    arm, link = scope["arm"], scope["link"]
    assert link == ["hub", "hub.1", "hub.2", "hub.3", "hub.4"] and arm.nq == 13
    w = umdms.statics.clamped_frequencies(arm, link)
    assert w[0] == pytest.approx(28.4, abs=0.05) and w[1] == pytest.approx(429, abs=1)
    p = umdms.zero_dynamics_poles(arm, arm.q_ref)
    real = np.sort(p[np.abs(p.imag) < 1e-9 * np.abs(p)].real)
    assert np.min(np.abs(real)) == pytest.approx(248.0, abs=0.5) and real.max() > 0


def check_the_benchmark_and_its_variants(scope: dict, tmp: Path) -> None:
    sol, problem, poles, umdms = scope["sol"], scope["problem"], scope["poles"], scope["umdms"]
    assert problem.t0 == 0.0 and problem.tf == pytest.approx(2.3)
    assert sol.success and sol.output_error()["dense_max"] < 1e-4
    stiff = umdms.examples.cart_three_arms()
    stiff_poles = np.sort(umdms.zero_dynamics_poles(stiff, stiff.q_ref).real)
    assert np.allclose(stiff_poles, [-24.7933, 28.3017], atol=1e-3)
    soft_poles = np.sort(poles.real)
    assert np.all(poles.imag == 0) and soft_poles[0] < 0 < soft_poles[1]
    assert np.all(np.abs(soft_poles) < 0.9 * np.abs(stiff_poles))  # a softer joint: slower zero dynamics


def check_the_five_bar(scope: dict, tmp: Path) -> None:
    dms, si, poles = scope["dms"], scope["si"], scope["poles"]
    assert np.all(poles.real < 0)  # minimum phase, as the page says
    assert dms.success and si.success and dms.output_error()["nodes_max"] < 1e-8
    # The page: peak inputs 0.38 % and 0.39 % apart, peak β 0.55 %.
    assert np.allclose(np.abs(dms.u).max(axis=0), np.abs(si.u).max(axis=0), rtol=5e-3)
    assert np.abs(dms.internal).max() == pytest.approx(np.abs(si.internal).max(), rel=7e-3)
    assert scope["phi"] < 1e-9 and scope["track"] < 1e-4


def check_a_sweep_from_python(scope: dict, tmp: Path) -> None:
    records, umdms = scope["records"], scope["umdms"]
    assert [(r["stiffness"], r["motion_time"]) for r in records] == [(k, t) for k in (20, 35, 50, 65, 80)
                                                                     for t in (1.2, 1.5)]
    assert all(r["success"] and r["tracking_error"] < 1e-3 for r in records)
    for t in (1.2, 1.5):  # a stiffer joint bends less
        beta = [r["peak_internal"] for r in records if r["motion_time"] == t]
        assert beta == sorted(beta, reverse=True)
    assert len(umdms.read_summary(tmp / "study")) == 10 and (tmp / "study" / "summary.csv").is_file()
    assert len(scope["fig"].axes) >= 5


CHECKS: dict[tuple[str, str], Callable[[dict, Path], None]] = {
    ("README.md", "Solving your own task"): check_solving_your_own_task,
    ("README.md", "Building a model"): check_building_a_model,
    ("examples.md", "§1 The paper's benchmark and its variants"): check_the_benchmark_and_its_variants,
    ("closed_loops.md", "§2 The five-bar parallel manipulator"): check_the_five_bar,
    ("sweeps.md", "§1 From Python"): check_a_sweep_from_python,
}


def test_every_python_block_has_its_checks():
    """A new block in a new section must come with assertions on its results."""
    groups = python_groups()
    assert set(groups) == set(CHECKS), f"python blocks without checks: {set(groups) - set(CHECKS)}"
    assert [len(groups[key]) for key in CHECKS] == [1, 4, 1, 1, 1]


# the benchmark's full solve and its plots; ten solves and their replays on a LocalCluster
SLOW = {("README.md", "Solving your own task"), ("sweeps.md", "§1 From Python")}


@pytest.mark.parametrize("key", [pytest.param(key, marks=[pytest.mark.slow] if key in SLOW else [], id=key[1])
                                 for key in CHECKS])
def test_python_blocks_run_as_written(key, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the snippets write run.npz and plots/ where they run
    scope: dict = {}
    for code in python_groups()[key]:
        exec(compile(code, key[0], "exec"), scope)
    CHECKS[key](scope, tmp_path)


# ---------------------------------------------------------------------------------------------- shell
def test_quick_start_is_what_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    (test_command,) = re.findall(r'^test_command="(.*)"$', ci, re.MULTILINE)
    quick = [code for section, code in blocks(ROOT / "README.md", "bash") if section == "Quick start"]
    assert len(quick) == 1
    assert quick[0].splitlines() == [
        "python3 -m venv .venv && . .venv/bin/activate && pip install . && umdms solve cart-three-arms --out results",
        test_command,
    ]


@pytest.mark.slow
def test_quick_start_solve_prints_what_the_readme_shows(tmp_path):
    """The iterations, objective values and results of the README's output block, from the CLI itself
    (times and the thread count depend on the machine and are not compared)."""
    (shown,) = [code for section, code in blocks(ROOT / "README.md", "") if section == "Quick start"]
    done = subprocess.run([sys.executable, "-m", "umdms", "solve", "cart-three-arms", "--out", "results"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    printed = done.stdout.splitlines()
    rows = lambda lines: [line.split()[:2] for line in lines if re.match(r"^\s+\d+\s", line)]
    assert rows(printed) == rows(shown.splitlines()) and len(rows(printed)) == 5  # iteration, objective
    untimed = lambda line: re.sub(r"\d+\.\d+ s\b", "", line)
    line = lambda lines, start: next(x for x in lines if x.startswith(start))
    for start in ("umdms DMS: success", "max |beta|", "wrote"):
        assert untimed(line(printed, start)) == untimed(line(shown.splitlines(), start))
    # The node error is rounding (its digits vary with the build); the dense error is the discretization's.
    errors = lambda text: [float(v) for v in re.findall(r"(?:nodes|dense) (\S+) m", text)]
    nodes, dense = errors(line(printed, "output error"))
    shown_dense = errors(line(shown.splitlines(), "output error"))[1]
    assert nodes < 1e-12 and dense == pytest.approx(shown_dense, rel=1e-2)
    assert (tmp_path / "results" / "summary.png").stat().st_size > 0


def test_bench_scripts_named_in_the_docs_exist():
    scripts = {words[1] for _, words in commands("python") if words[1].startswith("bench/")}
    assert len(scripts) >= 8
    missing = [path for path in sorted(scripts) if not (ROOT / path).is_file()]
    assert not missing, f"the docs name bench scripts that do not exist: {missing}"


def help_text(args: list[str]) -> str:
    done = subprocess.run([sys.executable, *args, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{args} --help failed: {done.stderr[-2000:]}"
    return done.stdout


def options(words: list[str]) -> set[str]:
    return {w.split("=")[0] for w in words if w.startswith("--")}


@pytest.mark.slow
def test_bench_commands_accept_the_options_the_docs_show():
    by_script: dict[str, set[str]] = {}
    for _, words in commands("python"):
        if words[1].startswith("bench/"):
            by_script.setdefault(words[1], set()).update(options(words[2:]))
    for script, shown in sorted(by_script.items()):
        text = help_text([script])
        unknown = [opt for opt in sorted(shown) if opt not in text]
        assert not unknown, f"{script} does not know {unknown}"


def umdms_commands() -> list[list[str]]:
    """umdms commands in bash blocks and in inline code of the pages."""
    found = [words for _, words in commands("umdms")]
    for page in PAGES:
        for inline in re.findall(r"`(umdms (?:check|solve|sweep)[^`]*)`", page.read_text(encoding="utf-8")):
            found.append(shlex.split(inline.replace("[", "").replace("]", "")))
    return found


@pytest.mark.slow
def test_umdms_commands_in_the_docs_exist_with_their_options():
    found = umdms_commands()
    assert {words[1] for words in found} == {"check", "solve", "sweep"}
    for sub in sorted({words[1] for words in found}):
        text = help_text(["-m", "umdms", sub])
        for words in found:
            if words[1] != sub:
                continue
            unknown = [opt for opt in sorted(options(words)) if opt not in text]
            example = [w for w in words[2:] if not w.startswith("-")][:1]
            assert not unknown, f"umdms {sub} does not know {unknown}"
            assert all(e in text for e in example), f"umdms {sub} does not know the example {example}"


# ---------------------------------------------------------------------------------------------- references
def test_files_and_figures_the_docs_cite_exist():
    missing = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for figure in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
            if not (page.parent / figure).is_file():
                missing.append(f"{page.name}: figure {figure}")
        for path in re.findall(r"`((?:docs|bench|tests|python|cpp|\.ci)/[\w./-]+)`", text):
            if not (ROOT / path).exists() and not (ROOT / path.split(" ")[0]).exists():
                missing.append(f"{page.name}: {path}")
    assert not missing, missing


def section_numbers(page: Path) -> set[str]:
    return set(re.findall(r"^#{2,4} §([\d.]+)", page.read_text(encoding="utf-8"), re.MULTILINE))


def test_cited_sections_exist():
    """``docs/X.md §N`` (and ``§N–M``) in the pages and in code comments name a numbered section of X."""
    cited = re.compile(r"docs/(\w+)\.md`? §(\d+(?:\.\d+)?)(?:[–-](\d+(?:\.\d+)?))?")
    sources = PAGES + [p for d in ("python", "cpp", "bench", "tests") for p in (ROOT / d).rglob("*")
                       if p.suffix in (".py", ".hpp", ".cpp", ".md") and p.name != "test_docs.py"]
    bad = []
    for source in sources:
        for name, first, last in cited.findall(source.read_text(encoding="utf-8")):
            target = ROOT / "docs" / f"{name}.md"
            have = section_numbers(target) if target.is_file() else set()
            bad += [f"{source.name}: docs/{name}.md §{n}" for n in (first, last) if n and n not in have]
    assert not bad, bad
    assert {"1", "2", "2.4", "4", "6.3", "8.2"} <= section_numbers(ROOT / "docs" / "theory.md")


def test_tests_the_docs_name_exist():
    defined = set()
    for test_file in (ROOT / "tests").glob("test_*.py"):
        defined |= set(re.findall(r"^\s*def (test_\w+)", test_file.read_text(encoding="utf-8"), re.MULTILINE))
    named = {n for page in PAGES + [ROOT / "CHANGELOG.md"]
             for n in re.findall(r"`(test_\w+)`", page.read_text(encoding="utf-8"))}
    missing = named - defined
    assert named and not missing, f"the docs name tests that do not exist: {sorted(missing)}"
