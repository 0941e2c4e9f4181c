"""The flexible-link plots: what they draw is the solution's link (positions, magnified deformation,
tip deflection and rotation), and bad node lists are refused naming the node."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from matplotlib.figure import Figure

import umdms
from umdms.examples.flexible_cart_arms import flexible_cart_arms_problem, link_nodes
from umdms.plots import plot_link_deformation, plot_link_shapes


@pytest.fixture(scope="module")
def sol():
    """The rigid-motion guess of the benchmark at n = 2 (max_iter = 0: no iteration), with a bend
    added to the strip's middle node so that the link is deformed."""
    s = umdms.solve_dms(flexible_cart_arms_problem(2), N=40, M=5, threads=1, max_iter=0, progress=False)
    model = s.model
    q = s.q.copy()
    mid = link_nodes(model)[1]
    bump = 0.01 * np.sin(np.pi * s.t / s.t[-1])  # 1 cm at mid-time in the middle's y, twice that in the tip's y and rotation
    q[:, model.index(mid, "y")] += bump
    q[:, model.index(link_nodes(model)[-1], "y")] += 2 * bump
    q[:, model.index(link_nodes(model)[-1], "theta")] += 2 * bump
    return dataclasses.replace(s, q=q)


def test_shapes_draw_the_link_nodes_and_magnify_only_the_deformation(sol):
    nodes = link_nodes(sol.model)
    fig = plot_link_shapes(sol, nodes, times=[0.0, 1.0, 2.0], scale=1.0)
    assert isinstance(fig, Figure)
    lines = fig.axes[0].lines
    assert len(lines) == 1 + 2 * 3  # the tip path, then (mechanism, link) per snapshot
    k = int(np.abs(sol.t - 1.0).argmin())
    idx = [(sol.model.index(n, "x"), sol.model.index(n, "y")) for n in nodes]
    link = np.column_stack(lines[4].get_data())
    np.testing.assert_allclose(link, [[sol.q[k, i], sol.q[k, j]] for i, j in idx], atol=1e-12)
    mech = np.column_stack(lines[3].get_data())  # cart hinge, arm 1, arm 2's proximal end, the link's root
    np.testing.assert_allclose(mech[-1], link[0], atol=1e-12)
    assert len(mech) == 4
    # magnified 10 times: the root stays, the displacement from the rigid continuation grows 10 times
    big = np.column_stack(plot_link_shapes(sol, nodes, times=[1.0], scale=10.0).axes[0].lines[2].get_data())
    th = sol.q[k, sol.model.index(nodes[0], "theta")]
    s = np.array([0.0, 0.25, 0.5])
    rigid = link[0] + s[:, None] * np.array([np.cos(th), np.sin(th)])
    np.testing.assert_allclose(big - rigid, 10.0 * (link - rigid), atol=1e-12)
    assert np.abs(link - rigid).max() > 1e-3  # the check above is not of a straight link
    assert "x10" in fig_title(plot_link_shapes(sol, nodes, times=[1.0], scale=10.0))


def fig_title(fig: Figure) -> str:
    return fig.axes[0].get_title()


def test_shapes_default_to_eight_snapshots_and_a_stated_magnification(sol):
    fig = plot_link_shapes(sol, link_nodes(sol.model))
    assert len(fig.axes[0].lines) == 1 + 2 * 8
    assert "deformation x" in fig_title(fig)


def test_deformation_plots_the_tip_deflection_and_rotation(sol):
    nodes = link_nodes(sol.model)
    fig = plot_link_deformation(sol, nodes)
    assert isinstance(fig, Figure)
    assert [len(ax.lines) for ax in fig.axes] == [1, 1]
    t, w = fig.axes[0].lines[0].get_data()
    _, rot = fig.axes[1].lines[0].get_data()
    np.testing.assert_allclose(rot, sol.internal, atol=1e-12)  # the problem's internal coordinate is θ_tip − θ_root
    m, q = sol.model, sol.q
    th = q[:, m.index(nodes[0], "theta")]
    d = q[:, [m.index(nodes[-1], "x"), m.index(nodes[-1], "y")]] - q[:, [m.index(nodes[0], "x"), m.index(nodes[0], "y")]]
    np.testing.assert_allclose(w, -np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1], atol=1e-12)
    assert np.abs(w).max() > 1e-3


@pytest.mark.parametrize("plot", [plot_link_shapes, plot_link_deformation])
def test_bad_nodes_are_refused_naming_the_node(sol, plot):
    with pytest.raises(ValueError, match="'nowhere'"):
        plot(sol, ["link", "nowhere"])
    with pytest.raises(ValueError, match="'3'"):  # node 3 has x and y, no rotation: not a beam node
        plot(sol, ["3", "link.1"])
    with pytest.raises(ValueError, match="at least two"):
        plot(sol, ["link"])
    with pytest.raises(TypeError, match="nodes"):
        plot(sol, "link")


def test_shapes_refuse_times_outside_the_solution(sol):
    with pytest.raises(ValueError, match="times"):
        plot_link_shapes(sol, link_nodes(sol.model), times=[3.0])
