"""The core's settings structs as bound: named fields, keyword construction, and the NLPs they configure."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from umdms import _core
from umdms.examples import cart_three_arms_problem
from umdms.shooting import rigid_motion

PROBLEM = cart_three_arms_problem()


def test_settings_are_built_by_name_only():
    with pytest.raises(TypeError):
        _core.ShootingSettings(80, 5)
    with pytest.raises(TypeError):
        _core.NewtonSettings(1e-10, 25)
    s = _core.ShootingSettings(N=7, M=3, rho_inf=0.5, newton=_core.NewtonSettings(tol=1e-9, max_iter=12), threads=2)
    assert (s.N, s.M, s.rho_inf, s.newton.tol, s.newton.max_iter, s.threads) == (7, 3, 0.5, 1e-9, 12, 2)
    assert repr(s).startswith("ShootingSettings(N=7, M=3, t0=0.0, tf=1.0, rho_inf=0.5, newton=NewtonSettings(tol=1e-09")
    d = _core.TranscriptionSettings(K=30, t0=0.5, tf=2.5)
    assert (d.K, d.t0, d.tf) == (30, 0.5, 2.5)
    i = _core.IntegrationSettings(h=0.01, rho_inf=0.5)
    assert (i.h, i.rho_inf, i.newton.tol) == (0.01, 0.5, _core.NewtonSettings().tol)
    i.rho_inf = 0.9  # the generalized-alpha parameters follow
    assert i.rho_inf == 0.9 and repr(i) == ("IntegrationSettings(h=0.01, rho_inf=0.9, newton=NewtonSettings(tol=1e-10, "
                                            "max_iter=25, linear_algebra='auto'), method='generalized-alpha', stages=3)")
    i.method, i.stages = "radau-iia", 2
    assert (i.method, i.stages) == ("radau-iia", 2)
    with pytest.raises(ValueError, match="method must be 'generalized-alpha' or 'radau-iia'"):
        i.method = "radau"
    assert _core.ShootingSettings(method="radau-iia", stages=1).method == "radau-iia"
    with pytest.raises(ValueError, match="rho_inf"):
        i.rho_inf = 1.5
    with pytest.raises(TypeError):
        _core.IntegrationSettings(0.01)


@pytest.mark.parametrize("settings, message", [
    (dict(h=0.0), "settings.h must be a positive finite step"),
    (dict(h=float("inf")), "settings.h must be a positive finite step"),
    (dict(newton=_core.NewtonSettings(tol=-1.0)), "settings.newton.tol must be a positive finite number"),
    (dict(newton=_core.NewtonSettings(max_iter=0)), "settings.newton.max_iter must be >= 1"),
])
def test_bad_integration_settings_are_refused_by_name(settings, message):
    model = PROBLEM.model
    s = _core.IntegrationSettings(**settings)
    with pytest.raises(ValueError, match=message):
        _core.simulate(model.core, model.q_ref, np.zeros(model.nq), 0.0, np.zeros((3, model.n_inputs)), s)
    with pytest.raises(ValueError, match=message):
        _core.shooting_interval(model.core, model.q_ref, np.zeros(model.nq), np.zeros(3), np.zeros(3), 0.0, 2, s)
    with pytest.raises(ValueError, match=message):
        _core.Stepper(model.core, s)


def test_the_nlp_is_sized_and_stepped_by_its_settings():
    N, M = 6, 4
    t = np.linspace(PROBLEM.t0, PROBLEM.tf, N + 1)
    rigid = rigid_motion(PROBLEM, t)
    settings = _core.ShootingSettings(N=N, M=M, t0=PROBLEM.t0, tf=PROBLEM.tf, rho_inf=0.8)
    nlp = _core.ShootingNLP(PROBLEM.model.core, settings, PROBLEM.trajectory(t), PROBLEM.objective_terms(N, rigid.q))
    model = PROBLEM.model
    assert nlp.n_variables == (N + 1) * (2 * model.nq + model.n_inputs)
    assert nlp.step == pytest.approx((PROBLEM.tf - PROBLEM.t0) / (N * M), rel=1e-15)
    assert (nlp.settings.N, nlp.settings.M, nlp.settings.newton.tol) == (N, M, settings.newton.tol)
    settings.N = 99  # the NLP keeps its own copy
    assert nlp.settings.N == N
    dt = _core.TranscriptionNLP(model.core, _core.TranscriptionSettings(K=N, t0=PROBLEM.t0, tf=PROBLEM.tf),
                                PROBLEM.trajectory(t), PROBLEM.objective_terms(N, rigid.q))
    r, m, s = model.nq, model.n_constraints, model.n_inputs
    assert dt.variables_per_step == 4 * r + m + s
    assert dt.n_variables == (N + 1) * dt.variables_per_step


@pytest.mark.parametrize("settings, message", [
    (dict(N=0), "N must be >= 1"),
    (dict(M=0), "M must be >= 1"),
    (dict(threads=0), "threads must be >= 1"),
    (dict(t0=1.0, tf=1.0), "t0 < tf"),
    (dict(tf=float("nan")), "t0 < tf"),
    (dict(newton=_core.NewtonSettings(tol=0.0)), "newton.tol must be a positive finite number"),
    (dict(newton=_core.NewtonSettings(max_iter=0)), "newton.max_iter must be >= 1"),
    (dict(rho_inf=1.5), "rho_inf"),
])
def test_bad_shooting_settings_are_refused_by_name(settings, message):
    settings = {"N": 2, **settings}
    y_d = np.zeros((max(settings["N"], 0) + 1, 3))  # the right shape: only the named setting is wrong
    with pytest.raises(ValueError, match=message):
        _core.ShootingNLP(PROBLEM.model.core, _core.ShootingSettings(**settings), y_d, [])


def test_bad_transcription_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="number of steps must be >= 1"):
        _core.TranscriptionNLP(PROBLEM.model.core, _core.TranscriptionSettings(K=0), np.zeros((1, 3)), [])
    with pytest.raises(ValueError, match="t0 < tf"):
        _core.TranscriptionNLP(PROBLEM.model.core, _core.TranscriptionSettings(K=2, t0=2.0, tf=1.0),
                               np.zeros((3, 3)), [])


def test_the_jacobian_count_is_the_structure_built():
    for N in (1, 5, 17):
        t = np.linspace(PROBLEM.t0, PROBLEM.tf, N + 1)
        nlp = _core.ShootingNLP(PROBLEM.model.core, _core.ShootingSettings(N=N, M=2, t0=PROBLEM.t0, tf=PROBLEM.tf),
                                PROBLEM.trajectory(t), [])
        assert _core.ShootingNLP.jacobian_nonzeros(PROBLEM.model.core, N) == nlp.n_nonzeros
        rows, _ = nlp.jacobian_structure()
        assert rows.size == nlp.n_nonzeros


# A fresh interpreter measures what one construction adds to its resident memory, with nothing of
# this process's heap in the way; each script prints its measurement and the core's count last.
_PRELUDE = """
import sys
import numpy as np
import umdms
from umdms import _core
from umdms.examples import cart_three_arms_problem

def resident():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096
"""


def _measure(tmp_path, script: str, *args) -> list[int]:
    path = tmp_path / "measure.py"
    path.write_text(_PRELUDE + script)
    proc = subprocess.run([sys.executable, str(path), *map(str, args)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return [int(w) for w in proc.stdout.splitlines()[-1].split()]  # an editable install may print first


# Resident memory that constructing a large ShootingNLP adds (its matrices are zero-filled, so every page it
# allocates is touched), against the core's own count.
_GROWTH = """

p = cart_three_arms_problem()
N, M = int(sys.argv[1]), int(sys.argv[2])
s = _core.ShootingSettings(N=N, M=M, t0=p.t0, tf=p.tf)
Y = p.trajectory(np.linspace(p.t0, p.tf, N + 1))
before = resident()
nlp = _core.ShootingNLP(p.model.core, s, Y, [])
print(resident() - before, _core.ShootingNLP.memory_bytes(p.model.core, s))
"""


@pytest.mark.parametrize("N, M", [(3000, 5), (1000, 40)])
def test_the_memory_estimate_is_what_constructing_the_nlp_allocates(tmp_path, N, M):
    measured, estimate = _measure(tmp_path, _GROWTH, N, M)
    # The estimate counts what the objects hold; the allocator adds its headers and rounding, and a
    # few freed pages may be reused, so the measured growth lies a little above or below it.
    assert 0.9 * estimate <= measured <= 1.1 * estimate, (measured, estimate)


def test_the_transcription_jacobian_count_is_the_structure_built():
    model = PROBLEM.model
    for K in (1, 4, 11):
        t = np.linspace(PROBLEM.t0, PROBLEM.tf, K + 1)
        Y, Yd, _ = PROBLEM.trajectory.evaluate(t)
        nlp = _core.TranscriptionNLP(model.core, _core.TranscriptionSettings(K=K, t0=PROBLEM.t0, tf=PROBLEM.tf),
                                     Y, [], Yd[0])
        assert _core.TranscriptionNLP.jacobian_nonzeros(model.core, K) == nlp.n_nonzeros


_DT_GROWTH = """

p = cart_three_arms_problem()
K = int(sys.argv[1])
s = _core.TranscriptionSettings(K=K, t0=p.t0, tf=p.tf)
Y = np.zeros((K + 1, p.model.n_outputs))
estimate = _core.TranscriptionNLP.memory_bytes(p.model.core, s)
before = resident()
nlp = _core.TranscriptionNLP(p.model.core, s, Y, [], np.zeros(p.model.n_outputs))
print(resident() - before, estimate)
"""


def test_the_transcription_memory_estimate_is_what_constructing_it_allocates(tmp_path):
    """As for DMS: the resident memory that constructing a DT NLP adds is the core's count to 10 %
    (measured 153.2 MB against 153.6 MB at K = 60 000, nearly all of it the Jacobian structure)."""
    measured, estimate = _measure(tmp_path, _DT_GROWTH, 60000)
    assert 0.9 * estimate <= measured <= 1.1 * estimate, (measured, estimate)


_KKT_GROWTH = """
from umdms.shooting import rigid_motion

p = cart_three_arms_problem()
N = int(sys.argv[1])
t = np.linspace(p.t0, p.tf, N + 1)
rigid = rigid_motion(p, t)
nlp = _core.ShootingNLP(p.model.core, _core.ShootingSettings(N=N, M=5, t0=p.t0, tf=p.tf), p.trajectory(t),
                        p.objective_terms(N, rigid.q))
x = np.hstack([rigid.q, rigid.v, rigid.u]).ravel()
out = nlp.evaluate(x, True)
rows, cols = nlp.jacobian_structure()
before = resident()
kkt = _core.EqualityKKT(nlp.n_constraints, nlp.n_variables, rows, cols)
assert kkt.factorize(out["jac"])
grown = resident() - before
sizes = kkt.group_sizes
print(grown, _core.EqualityKKT.factor_bytes(len(sizes), max(sizes), kkt.max_dense_columns, max(kkt.panel_rows)),
      int(kkt.orthogonal))
"""


def test_the_kkt_factor_count_bounds_what_factorizing_allocates(tmp_path):
    """EqualityKKT.factor_bytes (groups × their largest rows and dense columns, double and extended
    factor) bounds the resident memory that building and factorizing the benchmark's KKT system adds,
    and not by an order of magnitude (measured 21.4 MB against 72.0 MB at N = 400, double factor)."""
    measured, bound, orthogonal = _measure(tmp_path, _KKT_GROWTH, 400)
    assert measured <= bound and measured >= (0.5 if orthogonal else 0.2) * bound, (measured, bound, orthogonal)
