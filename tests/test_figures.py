"""Every figure the study and the example write is legible and every verdict it states is true.

Legible (``check_figure``, run on each figure where ``study.figures._save`` writes it): no text
outside the canvas or overlapping another text (matplotlib's text extents from the renderer),
panel labels "(a)", "(b)", ... unique and in reading order, every axis that shows tick labels
labelled with a unit in brackets. The figures are drawn from synthetic runs of 4 s (fast; the
shapes of a real run: a transient, then a settled signal; 10 ms samples, so that an SMC's
sign-flipping line is quick to draw), so this file needs no FMU.

The verdicts (``study.verdicts``) are checked on known signals, and a planted run whose verdict
flips changes the figure's title (the report sentence: tests/test_study.py).
"""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.text import Text  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Text3D  # noqa: E402

from spacerobot import robot  # noqa: E402
from spacerobot.config import CHANNELS, COORDINATES  # noqa: E402
from spacerobot.fuzzy import FuzzyMap  # noqa: E402
from study import example, figures, measures, paper, verdicts  # noqa: E402

UNIT = re.compile(r"\[[^\]]+\]")
PANEL = re.compile(r"^\(([a-z]'*)\)")


# -- the checks -------------------------------------------------------------------------------
def _drawn_texts(fig) -> list[Text]:
    """The texts the renderer draws: every visible non-empty Text of the figure, tick labels
    only for the ticks drawn (an axis keeps label objects for ticks outside its view)."""
    ticks = set()
    drawn = []
    for ax in fig.axes:
        axes = [getattr(ax, f"{a}axis") for a in ("x", "y", "z") if hasattr(ax, f"{a}axis")]
        for axis in axes:
            every = axis.get_major_ticks() + axis.get_minor_ticks()
            ticks.update(id(t.label1) for t in every)
            ticks.update(id(t.label2) for t in every)
            if ax.name == "3d":
                continue  # rotated 3D tick labels: checked for the canvas only, below
            for t in axis._update_ticks():
                drawn += [lab for lab in (t.label1, t.label2) if lab.get_visible()]
    for t in fig.findobj(Text):
        if id(t) not in ticks:
            drawn.append(t)
    return [t for t in drawn if t.get_visible() and t.get_text().strip()
            and (t.axes is None or t.axes.get_visible())]


def _extent(t: Text, renderer):
    """The window extent of ``t`` as drawn; a text placed in 3D (``Text3D``) holds its data
    position outside ``draw``, so it is projected as draw does."""
    if isinstance(t, Text3D):
        x, y, _ = proj3d.proj_transform(*t.get_position_3d(), t.axes.get_proj())
        with matplotlib.cbook._setattr_cm(t, _x=x, _y=y):
            return t.get_window_extent(renderer)
    return t.get_window_extent(renderer)


def check_figure(fig) -> list[str]:
    """The legibility problems of ``fig`` (empty: none)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    width, height = fig.canvas.get_width_height()
    problems = []
    boxes = []
    for t in _drawn_texts(fig):
        bb = _extent(t, renderer)
        if bb.x0 < -0.5 or bb.y0 < -0.5 or bb.x1 > width + 0.5 or bb.y1 > height + 0.5:
            problems.append(f"outside the canvas: {t.get_text()!r}")
        boxes.append((t, bb))
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1:]:
            w = min(ba.x1, bb.x1) - max(ba.x0, bb.x0)
            h = min(ba.y1, bb.y1) - max(ba.y0, bb.y0)
            if w > 1.0 and h > 1.0:  # more than a pixel each way
                problems.append(f"overlap: {a.get_text()!r} and {b.get_text()!r}")
    labels = []
    for ax in fig.axes:
        for loc in ("left", "center", "right"):
            m = PANEL.match(ax.get_title(loc))
            if m:
                labels.append(m.group(1))
        names = ("x", "y", "z") if ax.name == "3d" else ("x", "y")
        for a in names:
            axis = getattr(ax, f"{a}axis")
            shown = ax.name == "3d" or any(
                lab.get_visible() and lab.get_text() for t in axis._update_ticks()
                for lab in (t.label1, t.label2))
            label = axis.get_label_text()
            if shown and not UNIT.search(label):
                problems.append(f"{a} axis without a unit: {label!r} ({ax.get_title()!r})")
    expected = [chr(ord("a") + k) for k in range(len(labels))]
    if labels != expected:
        problems.append(f"panel labels {labels}, expected {expected}")
    return problems


@pytest.fixture
def checked(monkeypatch):
    """Check every figure ``study.figures._save`` writes; ``{file name: fig suptitle}``."""
    seen = {}
    save = figures._save

    def checking_save(fig, out):
        problems = check_figure(fig)
        assert not problems, (Path(out).name, problems)
        sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
        seen[Path(out).name] = sup
        return save(fig, out)

    monkeypatch.setattr(figures, "_save", checking_save)
    return seen


# -- synthetic runs ---------------------------------------------------------------------------
T = np.linspace(0.0, 4.0, 4001)


def synthetic_run(seed: int, chatter: float = 0.0, stop: float = 4.0) -> dict:
    """A run's columns shaped like the study's: quintic q_des over [0, stop/2], an error that
    decays from a deviation, an actuation with a transient then small, surfaces that decay;
    ``chatter``: a sign-flipping term of that amplitude on u (SMC)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, stop, int(round(stop * 100)) + 1)  # h = 10 ms: a few hundred vertices
    tau = np.clip(t / (stop / 2), 0, 1)
    blend = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    out = {"time": t}
    for k, c in enumerate(COORDINATES):
        q_des = 0.2 * (k % 3 + 1) * blend
        e0 = rng.uniform(0.01, 0.05)
        out[f"Trajectory.q_des.{c}"] = q_des
        out[f"Plant.q.{c}"] = q_des + e0 * np.exp(-2 * t)
        out[f"Controller.s.{c}"] = 3 * e0 * np.exp(-2.1 * t)
    flip = np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    for k, ch in enumerate(CHANNELS):
        out[f"Controller.u.{ch}"] = (-20 * np.exp(-3 * t) + 0.1 * np.sin(t + k)
                                     + chatter * flip)
    ee = np.array([0.5, 0.0, 1.0])
    for a, v in zip("xyz", ee):
        out[f"Plant.ee.{a}"] = v + 0.01 * blend
    return out


def synthetic_runs() -> dict:
    runs = {}
    for i, case in enumerate(paper.PAPER_VARIANTS):
        runs[case] = synthetic_run(i, chatter=0.5 if case.startswith("smc") else 0.0)
    return runs


# -- every figure -----------------------------------------------------------------------------
def test_every_figure_of_the_study_is_legible(tmp_path, checked):
    names = figures.register(synthetic_runs(), tmp_path, window=1.0, trajectory=(0.0, 2.0))
    paths = figures.submit(None, names)
    assert sorted(checked) == sorted(p.name for p in paths.values()) and len(checked) == 8


def test_the_example_figure_is_legible_and_plots_the_errors(tmp_path, checked):
    desc = robot.nominal()
    runs = {"fsmc": synthetic_run(0), "smc": synthetic_run(1, chatter=0.1)}
    example._figure(runs, desc.coordinates(), tmp_path / "joints.png")
    assert list(checked) == ["joints.png"] and "error" in checked["joints.png"]


def test_the_dual_arm_figure_is_legible(tmp_path, checked):
    from study import arms
    desc = robot.load(example.preset_file("dual-paper"))
    runs = {}
    for k, case in enumerate(("fsmc", "smc")):
        t = np.linspace(0.0, 2.0, 201)
        run = {"time": t}
        for c in desc.coordinates():
            run[f"Trajectory.q_des.{c.name}"] = 0.1 * t
            run[f"Plant.q.{c.name}"] = 0.1 * t + 0.01 * np.exp(-t)
        for i, arm in enumerate(arms.arm_joints(desc)):
            for a, v in zip("xyz", (0.5 + 0.1 * t, (-1) ** i * (0.5 + 0.05 * t), 0.2 * t + k)):
                run[f"Plant.ee.{arm}.{a}"] = v
        runs[case] = run
    arms.path_figure(desc, runs, tmp_path / "arms.png")
    assert list(checked) == ["arms.png"]


def test_the_checker_catches_what_it_is_for():
    fig, axes = plt.subplots(1, 2)
    axes[0].set_title("(a) one")
    axes[1].set_title("(a) two")  # a repeated label
    axes[0].set_xlabel("time t [s]")
    axes[0].set_ylabel("torque")  # no unit
    axes[1].set_xlabel("time t [s]")
    axes[1].set_ylabel("x [m]")
    fig.text(0.5, 0.5, "here")
    fig.text(0.5, 0.5, "and here")  # on top of the first
    fig.text(0.99, 0.5, "cut off at the right edge")
    problems = check_figure(fig)
    plt.close(fig)
    assert any("panel labels ['a', 'a']" in p for p in problems), problems
    assert any("y axis without a unit: 'torque'" in p for p in problems), problems
    assert any("overlap: 'here' and 'and here'" in p for p in problems), problems
    assert any("outside the canvas: 'cut off" in p for p in problems), problems


# -- the verdicts on known signals ------------------------------------------------------------
def _u(**channels) -> np.ndarray:
    u = np.zeros((len(T), len(CHANNELS)))
    for ch, v in channels.items():
        u[:, CHANNELS.index(ch)] = v
    return u


def test_the_steady_state_peak_is_of_the_magnitude():
    # a negative excursion counts: max |u|, not max u (a planted max(u) fails here)
    u = _u(tau1=np.where(T >= 3.5, -0.7, 0.1))
    np.testing.assert_array_equal(measures.steady_state_peak(T, u, 1.0)[CHANNELS.index("tau1")], 0.7)
    v = verdicts.actuation_bounds(T, u, 1.0)
    joint = v["groups"][0]
    assert joint["window_peak"] == 0.7 and not joint["within_window"]
    assert not v["within_window"] and "over [3, 4] s too (tau1)" in v["words"]


def test_the_actuation_verdict_names_the_last_excursion():
    # tau2 beyond +-0.5 N m until t = 2.2 s (peak 0.52 at t = 1.6 s), then inside
    bump = np.where((T >= 1.0) & (T <= 2.2), 0.52 - 0.01 * np.abs(T - 1.6), 0.1)
    v = verdicts.actuation_bounds(T, _u(tau2=bump), 1.0)
    assert v["within_window"] and v["ever_outside"]
    assert v["last_outside"] == pytest.approx(2.2, abs=1e-3) and v["last_channel"] == "tau2"
    assert v["last_value"] == pytest.approx(0.52) and v["last_value_at"] == pytest.approx(1.6)
    assert v["words"] == ("outside the paper's bounds until t = 2.2 s (tau2 up to 0.52 N m at "
                          "t = 1.6 s), within them over [3, 4] s")
    quiet = verdicts.actuation_bounds(T, _u(tau2=0.1 + 0 * T), 1.0)
    assert quiet["words"] == "within the paper's bounds throughout"


def test_a_planted_excursion_flips_the_fig8_title(tmp_path, checked):
    run = synthetic_run(0)
    figures.fig8_actuation(run, tmp_path / "a.png", "fsmc-nominal", window=1.0)
    planted = dict(run)
    planted["Controller.u.force_y"] = np.where(run["time"] >= 3.5, -1.3, run["Controller.u.force_y"])
    figures.fig8_actuation(planted, tmp_path / "b.png", "fsmc-nominal", window=1.0)
    assert "within them over [3, 4] s" in checked["a.png"]
    assert "over [3, 4] s too (force_y)" in checked["b.png"]


def test_the_sliding_verdict_and_the_log_floor():
    s = np.outer(np.exp(-5 * T), np.ones(9))
    v = verdicts.sliding_convergence(T, s, 1.0)
    assert v["category"] == "vanishes" and v["words"] == "converge to the origin and stay there"
    assert not v["below_floor"] and v["floor_words"] == ""
    residual = s + 0.1
    assert verdicts.sliding_convergence(T, residual, 1.0)["category"] == "bounded"
    s[-1, 4] = 0.0  # an exact zero is drawn at the floor of the log axis: said
    assert verdicts.sliding_convergence(T, s, 1.0)["floor_words"] == "|s| < 1e-12 drawn at 1e-12"


def test_a_planted_residual_flips_the_fig9_title(tmp_path, checked):
    run = synthetic_run(0)
    figures.fig9_sliding(run, tmp_path / "a.png", "fsmc-nominal", window=1.0)
    planted = dict(run, **{"Controller.s.th2": run["Controller.s.th2"] + 0.05})
    figures.fig9_sliding(planted, tmp_path / "b.png", "fsmc-nominal", window=1.0)
    assert "converge to the origin and stay there" in checked["a.png"]
    assert "a bounded residual remains" in checked["b.png"]


def test_the_y_range_says_it_clips_only_where_it_does():
    y = np.where(T < 1.0, 10.0, 0.1)
    everything = np.ones_like(T, dtype=bool)
    full = verdicts.y_range(T, (y,), everything, 2.0)
    assert full["clipped"] and "is clipped" in full["words"] and full["largest"] == 10.0
    zoom = (T >= 3.0) & (T <= 3.02)  # a window after t = 2 s: nothing before it is shown
    assert verdicts.y_range(T, (y,), zoom, 2.0) == {**verdicts.y_range(T, (y,), zoom, 2.0),
                                                    "clipped": False, "words": ""}


def test_the_zoom_of_fig11_claims_no_clipping(tmp_path, checked):
    runs = synthetic_runs()
    figures.fig11_fsmc_vs_smc(runs["fsmc-nominal"], runs["smc-nominal"], tmp_path / "z.png",
                              "nominal", zoom=(3.0, 3.2))
    figures.fig11_fsmc_vs_smc(runs["fsmc-nominal"], runs["smc-nominal"], tmp_path / "f.png",
                              "nominal")
    assert "clipped" not in checked["z.png"] and "fitted" not in checked["z.png"]
    assert "the transient before is clipped" in checked["f.png"]


def test_the_fuzzy_verdict():
    assert verdicts.fuzzy_identity(FuzzyMap())["words"] == (
        "identity on [-5, 5], saturated at +-5 outside")
    wide = verdicts.fuzzy_identity(FuzzyMap(width=2.5))
    assert not wide["is_identity"] and wide["words"].startswith("not the identity on [-5, 5]")
