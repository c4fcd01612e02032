"""The reviewer's checks of tests/figure_checks.py find what they look for (so a clean report means something)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from figure_checks import figure_problems

from cdem.postproc.figures import pyplot


def test_a_careless_figure_is_sent_back():
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1], [0, 1], label="one")
    a.plot([0, 1], [1, 0], label="two")  # two labelled lines, no legend
    a.set_xlabel("platen strain (-)")  # "(-)" is no unit
    a.set_ylabel("stress")  # no unit
    b.pcolormesh(np.arange(3), np.arange(3), np.ones((2, 2)), cmap="jet")
    b.set_xlabel("x (mm)")
    b.set_ylabel("z (mm)")
    problems = figure_problems(Path("careless.png"), fig, "ucs_tiny")
    plt.close(fig)
    text = "\n".join(problems)
    assert "no title names the run" in text
    assert "'(-)'" in text and "y label 'stress' gives no unit" in text
    assert "2 labelled lines but no legend" in text
    assert "colour map jet" in text


def test_a_careful_figure_passes():
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="vs platen strain")
    ax.plot([0, 1], [0, 0.9], label="vs gauge strain")
    ax.legend()
    ax.set_xlabel("axial strain (per mille)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_title("ucs_tiny: uniaxial compression")
    assert figure_problems(Path("careful.png"), fig, "ucs_tiny") == []
    plt.close(fig)
