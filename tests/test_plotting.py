"""Plots and animations: the right objects come back, GIFs are written, bad input is refused."""

import gc

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.animation import FuncAnimation
from PIL import Image

from cartpole_course import (
    CartPoleParams,
    animate_cartpole,
    linear_policy,
    plot_forces,
    plot_states,
    save_gif,
    show_animation,
    simulate,
)


# Tests that build an animation only to inspect it: matplotlib warns when it is collected.
UNRENDERED = pytest.mark.filterwarnings("ignore:Animation was deleted without rendering")


@pytest.fixture(scope="session")
def rollout(lqr_gain):
    return simulate(linear_policy(lqr_gain), np.array([[0.3, 0, 0.1, 0], [-0.3, 0, -0.1, 0]]), 12)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_plot_states_one_and_many(rollout):
    axes = plot_states(rollout.times, rollout.states[:, 0])
    assert axes.shape == (4,) and all(len(ax.lines) == 1 for ax in axes)
    axes = plot_states(rollout.times, rollout.states, label=["right", "left"], degrees=True)
    assert all(len(ax.lines) == 2 for ax in axes)
    assert "deg" in axes[2].get_ylabel()
    np.testing.assert_allclose(axes[2].lines[0].get_ydata(), np.degrees(rollout.states[:, 0, 2]))


def test_plot_states_on_given_axes(rollout):
    fig, axes = plt.subplots(4, 1)
    out = plot_states(rollout.times, rollout.states[:, 0], axes=axes, color="k")
    assert all(a is b for a, b in zip(out, axes))


def test_plot_forces(rollout):
    ax = plot_forces(rollout.times, rollout.forces, force_limit=5.0, label="lqr")
    assert len(ax.lines) == 2 + 2  # two rollouts, two limit lines
    assert ax.lines[0].get_drawstyle() == "steps-post"
    fig, ax2 = plt.subplots()
    assert plot_forces(rollout.times[:-1], rollout.forces[:, 0], ax=ax2) is ax2


def test_animate_and_gif(rollout, tmp_path):
    params = CartPoleParams()
    anim = animate_cartpole(rollout.states[:, 0], params=params, forces=rollout.forces[:, 0], stride=3)
    assert isinstance(anim, FuncAnimation)
    path = save_gif(anim, tmp_path / "balance.gif", fps=10)
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 5  # 13 states, every 3rd
        assert im.size == (480, 200)  # 6 x 2.5 in at 80 dpi
    # the pole is drawn 2 * length long from the top of the cart
    anim._func(0)
    pole = anim._fig.axes[0].lines[-2]
    x, y = pole.get_data()
    assert np.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(2 * params.length)


@UNRENDERED
def test_default_stride_keeps_animations_small():
    states = np.zeros((1000, 4))
    anim = animate_cartpole(states, max_frames=150)
    assert len(list(anim.new_frame_seq())) <= 150
    del anim  # never rendered: collect it here, where its warning is filtered
    gc.collect()


def test_show_animation(rollout):
    from IPython.display import HTML

    anim = animate_cartpole(rollout.states[:4, 0], params=CartPoleParams.blog())
    html = show_animation(anim)
    assert isinstance(html, HTML) and "<script" in html.data
    # the book loads nothing from outside: matplotlib's Font Awesome CDN link is gone
    assert "http://" not in html.data and "https://" not in html.data


def _embedded_frames(html: str) -> list:
    import base64
    import io
    import re

    found = re.findall(r'data:image/png;base64,([^"]*)"', html)
    return [np.asarray(Image.open(io.BytesIO(base64.b64decode(b.replace("\\n", "")))).convert("RGB")) for b in found]


def test_show_animation_draws_what_matplotlib_draws(rollout):
    # show_animation blits (the still parts drawn once); matplotlib's to_jshtml redraws
    # whole figures. Same frames, same player; pixels differ only where the cart
    # meets the track line (drawing order), far below 1 % of the picture.
    states, forces = rollout.states[:, 0], rollout.forces[:, 0]
    anim = animate_cartpole(states, forces=forces, stride=2)
    ours = show_animation(anim, default_mode="loop").data
    assert not any(a.get_animated() for a in anim._fig.axes[0].get_children())  # left as it found them
    theirs = animate_cartpole(states, forces=forces, stride=2).to_jshtml(default_mode="loop")
    a, b = _embedded_frames(ours), _embedded_frames(theirs)
    assert len(a) == len(b) == 7  # 13 states, every 2nd
    for mine, reference in zip(a, b):
        assert mine.shape == reference.shape == (200, 480, 3)
        differ = np.any(np.abs(mine.astype(int) - reference.astype(int)) > 8, axis=-1)
        assert differ.mean() < 0.01
    assert 'checked' in ours and ours.count("<script") == theirs.count("<script")


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda r: plot_states(r.times, r.states[:, 0, :3]), ValueError, r"states must have shape \(T, 4\)"),
        (lambda r: plot_states(r.times[:-1], r.states[:, 0]), ValueError, r"T = len\(times\) = 12"),
        (lambda r: plot_states(r.times, r.states, label=["one"]), ValueError, r"label must be a string or a sequence of 2"),
        (lambda r: plot_states("t", r.states), TypeError, r"times must be an array of numbers"),
        (lambda r: plot_forces(r.times[:5], r.forces), ValueError, r"times must have length T or T \+ 1"),
        (lambda r: plot_forces(r.times, r.forces, force_limit=-1), ValueError, r"force_limit must be finite and > 0"),
        (lambda r: animate_cartpole(r.states), ValueError, r"states must have shape \(T, 4\)"),
        (lambda r: animate_cartpole(r.states[:, 0], params="blog"), TypeError, r"params must be a CartPoleParams"),
        (lambda r: animate_cartpole(r.states[:, 0], stride=0), ValueError, r"stride must be finite and > 0"),
        (lambda r: animate_cartpole(r.states[:, 0], stride=1.5), TypeError, r"stride must be an integer"),
        (lambda r: animate_cartpole(r.states[:, 0], dt=-0.02), ValueError, r"dt must be finite and > 0"),
        (lambda r: animate_cartpole(r.states[:, 0], forces=r.forces[:3, 0]), ValueError, r"forces must have shape \(12,\) or \(13,\)"),
        (lambda r: animate_cartpole(np.full((3, 4), np.nan)), ValueError, r"states must be finite"),
        (lambda r: save_gif("anim", "x.gif"), TypeError, r"anim must be a matplotlib Animation"),
        (lambda r: show_animation(None), TypeError, r"anim must be a matplotlib Animation"),
    ],
)
def test_bad_inputs(rollout, call, exc, match):
    with pytest.raises(exc, match=match):
        call(rollout)


@UNRENDERED
def test_save_gif_bad_paths(rollout, tmp_path):
    anim = animate_cartpole(rollout.states[:3, 0])
    with pytest.raises(ValueError, match=r"path must end in \.gif"):
        save_gif(anim, tmp_path / "x.mp4")
    with pytest.raises(ValueError, match=r"folder .* does not exist"):
        save_gif(anim, tmp_path / "missing" / "x.gif")
    with pytest.raises(TypeError, match=r"path must be a str or os.PathLike"):
        save_gif(anim, 3)
    with pytest.raises(ValueError, match=r"fps must be finite and > 0"):
        save_gif(anim, tmp_path / "x.gif", fps=0)
    with pytest.raises(ValueError, match=r"default_mode must be"):
        show_animation(anim, default_mode="bounce")
    del anim
    gc.collect()
