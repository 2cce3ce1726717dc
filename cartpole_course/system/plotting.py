"""Figures and animations of cart-pole trajectories.

Static plots (:func:`plot_states`, :func:`plot_forces`) draw on pyplot figures so
that notebooks show them inline. Animations (:func:`animate_cartpole`) are drawn
on a figure that pyplot does not manage, so a notebook cell shows only the
animation that :func:`show_animation` embeds, not a stray still frame. Frames
are kept small (6 x 2.5 inches at 80 dpi, at most about 150 of them by default)
so that the book stays light.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from .._validate import check_params, integer, positive_real
from ..params import CartPoleParams

__all__ = ["plot_states", "plot_forces", "animate_cartpole", "save_gif", "show_animation"]

_DEFAULT = CartPoleParams()

#: y-axis labels of the four state components (SI units).
STATE_LABELS = (r"$x$ (m)", r"$\dot x$ (m/s)", r"$\theta$ (rad)", r"$\dot\theta$ (rad/s)")
_DEG_LABELS = (r"$\theta$ (deg)", r"$\dot\theta$ (deg/s)")


# --------------------------------------------------------------------- checks
def _as_times(times, name="times") -> np.ndarray:
    try:
        t = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(times).__name__}") from exc
    if t.ndim != 1:
        raise ValueError(f"{name} must have shape (T,), got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{name} must be finite")
    return t


def _as_array(value, name) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc


def _labels(label, n: int, name="label") -> list:
    if label is None or isinstance(label, str):
        return [label] + [None] * (n - 1) if n else []
    label = list(label)
    if len(label) != n:
        raise ValueError(f"{name} must be a string or a sequence of {n} strings, got {len(label)} items")
    return label


def _positive(value, name, whole=False):
    """A number (``whole``: an integer) > 0: a TypeError for the wrong type, a ValueError unless finite and > 0."""
    if whole:
        value = integer(value, name, type_error=TypeError)
        return int(positive_real(value, name, type_error=TypeError))
    return positive_real(value, name, type_error=TypeError)


# --------------------------------------------------------------- static plots
def plot_states(times, states, axes=None, label=None, degrees: bool = False, **line_kwargs):
    """Plot the four state components against time, one panel each.

    Parameters
    ----------
    times : array_like, shape (T,)
        Times (s), for example :attr:`Rollout.times <cartpole_course.Rollout>`.
    states : array_like, shape (T, 4) or (T, N, 4)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]`` at each time;
        with shape (T, N, 4) each of the N trajectories is one line per panel.
    axes : array of 4 matplotlib Axes, optional
        Panels to draw on (in the order x, x_dot, theta, theta_dot). By default
        a new 2 x 2 figure.
    label : str or sequence of N str, optional
        Legend label(s) of the line(s).
    degrees : bool
        Show θ and θ̇ in degrees and degrees per second.
    **line_kwargs
        Passed to :meth:`matplotlib.axes.Axes.plot`.

    Returns
    -------
    ndarray of 4 matplotlib Axes, shape (4,)
    """
    t = _as_times(times)
    s = _as_array(states, "states")
    if s.ndim not in (2, 3) or s.shape[-1] != 4 or s.shape[0] != t.shape[0]:
        raise ValueError(
            f"states must have shape (T, 4) or (T, N, 4) with T = len(times) = {t.shape[0]}, "
            f"got shape {s.shape}"
        )
    if s.ndim == 2:
        s = s[:, None, :]
    labels = _labels(label, s.shape[1])
    if axes is None:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 2, figsize=(8, 4.5), sharex=True, layout="constrained")
    axes = np.asarray(axes, dtype=object).ravel()
    if axes.shape != (4,):
        raise ValueError(f"axes must hold 4 Axes, got {axes.shape[0]}")
    ylabels = list(STATE_LABELS)
    if degrees:
        s = s.copy()
        s[..., 2:] = np.degrees(s[..., 2:])
        ylabels[2:] = _DEG_LABELS
    for i, ax in enumerate(axes):
        for j in range(s.shape[1]):
            ax.plot(t, s[:, j, i], label=labels[j], **line_kwargs)
        ax.set_ylabel(ylabels[i])
        ax.grid(True, alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("t (s)")
    if any(lab is not None for lab in labels):
        axes[0].legend(fontsize="small")
    return axes


def plot_forces(times, forces, ax=None, label=None, force_limit=None, **line_kwargs):
    """Plot the force on the cart against time, as a zero-order hold.

    Parameters
    ----------
    times : array_like, shape (T,) or (T + 1,)
        Times (s) of the T forces; :attr:`Rollout.times` (length T + 1) is
        accepted and its last entry ignored.
    forces : array_like, shape (T,) or (T, N)
        Force (N) held over each step; N trajectories give N lines.
    ax : matplotlib Axes, optional
        By default a new figure.
    label : str or sequence of N str, optional
    force_limit : float, optional
        Draw dashed lines at ±force_limit (N).
    **line_kwargs
        Passed to :meth:`matplotlib.axes.Axes.plot`.

    Returns
    -------
    matplotlib Axes
    """
    t = _as_times(times)
    f = _as_array(forces, "forces")
    if f.ndim not in (1, 2):
        raise ValueError(f"forces must have shape (T,) or (T, N), got shape {f.shape}")
    if t.shape[0] == f.shape[0] + 1:
        t = t[:-1]
    if t.shape[0] != f.shape[0]:
        raise ValueError(
            f"times must have length T or T + 1 for forces of shape {f.shape}, got length {t.shape[0]}"
        )
    if f.ndim == 1:
        f = f[:, None]
    labels = _labels(label, f.shape[1])
    if force_limit is not None:
        force_limit = _positive(force_limit, "force_limit")
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 2.5), layout="constrained")
    line_kwargs.setdefault("drawstyle", "steps-post")
    for j in range(f.shape[1]):
        ax.plot(t, f[:, j], label=labels[j], **line_kwargs)
    if force_limit is not None:
        for sign in (-1, 1):
            ax.axhline(sign * force_limit, color="0.5", linestyle="--", linewidth=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("F (N)")
    ax.grid(True, alpha=0.3)
    if any(lab is not None for lab in labels):
        ax.legend(fontsize="small")
    return ax


# ------------------------------------------------------------------ drawing
class _CartPoleDrawing:
    """Artists of one cart-pole on an Axes, moved by :meth:`update`.

    Shared by :func:`animate_cartpole` and the environment's ``rgb_array`` render.
    The pole is drawn 2ℓ long (``params.length`` is pivot to centre of mass).
    """

    cart_width, cart_height = 0.4, 0.2  # m, for the picture only

    def __init__(self, ax, params: CartPoleParams, show_force: bool = False):
        from matplotlib.patches import FancyArrow, Rectangle

        self.ax, self.params = ax, params
        xt, pole = params.x_threshold, 2 * params.length
        half = xt + 0.5 * self.cart_width + 0.1
        ax.set_xlim(-half, half)
        ax.set_ylim(-0.15, self.cart_height + pole + 0.1)
        ax.set_aspect("equal")
        ax.set_yticks([])
        ax.set_xlabel("x (m)")
        ax.plot([-xt, xt], [0, 0], color="k", linewidth=1)
        for edge in (-xt, xt):
            ax.plot([edge, edge], [-0.08, 0.08], color="tab:red", linewidth=2)
        self.cart = Rectangle((0, 0), self.cart_width, self.cart_height, color="0.2")
        ax.add_patch(self.cart)
        (self.pole,) = ax.plot([], [], color="tab:brown", linewidth=4, solid_capstyle="round")
        (self.pivot,) = ax.plot([], [], "o", color="tab:blue", markersize=4)
        self.text = ax.text(0.01, 0.95, "", transform=ax.transAxes, va="top", fontsize=8)
        self.show_force = show_force
        self.arrow = None
        self._FancyArrow = FancyArrow

    def moving_artists(self) -> list:
        """The artists that change from frame to frame."""
        return [self.cart, self.pole, self.pivot, self.text] + ([self.arrow] if self.arrow is not None else [])

    def update(self, state, time=None, force=None) -> list:
        x, _, theta, _ = (float(v) for v in state)
        pole = 2 * self.params.length
        top = self.cart_height
        self.cart.set_xy((x - 0.5 * self.cart_width, 0.0))
        self.pole.set_data([x, x + pole * math.sin(theta)], [top, top + pole * math.cos(theta)])
        self.pivot.set_data([x], [top])
        artists = [self.cart, self.pole, self.pivot, self.text]
        words = []
        if time is not None:
            words.append(f"t = {time:.2f} s")
        if force is not None:
            words.append(f"F = {force:+.1f} N")
            if self.show_force:
                if self.arrow is not None:
                    self.arrow.remove()
                    self.arrow = None
                length = 0.5 * force / self.params.force_mag  # 0.5 m for force_mag
                if abs(length) > 0.01:
                    start = x + math.copysign(0.5 * self.cart_width, force)
                    self.arrow = self._FancyArrow(
                        start, 0.5 * top, length, 0.0, width=0.03, head_width=0.08,
                        head_length=min(0.06, abs(length)), length_includes_head=True,
                        color="tab:orange",
                    )
                    self.ax.add_patch(self.arrow)
                    artists.append(self.arrow)
        self.text.set_text("   ".join(words))
        return artists


def _agg_figure(figsize, dpi):
    """A figure outside pyplot, with an Agg canvas (so no notebook shows it by itself)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    # A fixed layout: a layout engine would be re-run at every frame.
    fig = Figure(figsize=figsize, dpi=dpi)
    fig.subplots_adjust(left=0.04, right=0.98, bottom=0.2, top=0.9)
    FigureCanvasAgg(fig)
    return fig


# ---------------------------------------------------------------- animations
def animate_cartpole(
    states,
    params: CartPoleParams = _DEFAULT,
    dt=None,
    forces=None,
    stride=None,
    max_frames: int = 150,
    figsize=(6.0, 2.5),
    dpi: int = 80,
    title=None,
):
    """Animate one cart-pole trajectory.

    Parameters
    ----------
    states : array_like, shape (T, 4)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]`` at times
        ``0, dt, 2 dt, ...``.
    params : CartPoleParams
        Gives the pole length (drawn 2ℓ long, as ℓ is pivot to centre of mass) and
        the track limits ±``x_threshold`` (red marks).
    dt : float, optional
        Time between states (s); default ``params.dt``.
    forces : array_like, shape (T - 1,) or (T,), optional
        Force (N) on the cart, drawn as an arrow and printed.
    stride : int, optional
        Draw every ``stride``-th state. By default the smallest stride giving at
        most ``max_frames`` frames.
    max_frames : int
        Frame budget used when ``stride`` is not given.
    figsize : (float, float)
        Figure size (inches).
    dpi : int
        Resolution (dots per inch).
    title : str, optional

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Plays in real time (interval ``1000 dt stride`` ms). Show it in a notebook
        with :func:`show_animation`, or write it with :func:`save_gif`.
    """
    check_params(params)
    s = _as_array(states, "states")
    if s.ndim != 2 or s.shape[-1] != 4 or s.shape[0] < 1:
        raise ValueError(f"states must have shape (T, 4) with T >= 1, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ValueError("states must be finite")
    dt = params.dt if dt is None else _positive(dt, "dt")
    if forces is not None:
        f = _as_array(forces, "forces")
        if f.ndim != 1 or f.shape[0] not in (s.shape[0] - 1, s.shape[0]):
            raise ValueError(
                f"forces must have shape ({s.shape[0] - 1},) or ({s.shape[0]},) for "
                f"states of shape {s.shape}, got shape {f.shape}"
            )
        f = np.append(f, f[-1:]) if f.shape[0] < s.shape[0] and f.size else f
    max_frames = _positive(max_frames, "max_frames", whole=True)
    if stride is None:
        stride = max(1, math.ceil(s.shape[0] / max_frames))
    stride = _positive(stride, "stride", whole=True)
    frames = np.arange(0, s.shape[0], stride)

    fig = _agg_figure(tuple(figsize), _positive(dpi, "dpi", whole=True))
    ax = fig.add_subplot()
    if title is not None:
        ax.set_title(title, fontsize=9)
    drawing = _CartPoleDrawing(ax, params, show_force=forces is not None)
    return _cartpole_animation(fig, drawing, s, None if forces is None else f, frames, dt, stride)


def _cartpole_animation(fig, drawing, states, forces, frames, dt, stride):
    """A :class:`CartPoleAnimation` (built here so that matplotlib is imported only when it is needed)."""
    from matplotlib.animation import FuncAnimation

    class CartPoleAnimation(FuncAnimation):
        """A FuncAnimation of one trajectory that can also render its frames fast, by blitting.

        matplotlib's ``to_jshtml`` redraws the whole figure twice per frame (once to
        advance, once to save). :meth:`frame_images` draws the still parts once and
        then only the cart, pole, arrow and caption per frame.
        """

        def draw(self, k):
            force = None if forces is None or not forces.size else float(forces[k])
            return drawing.update(states[k], time=k * dt, force=force)

        def frame_images(self) -> list:
            """The frames, a list of RGB arrays of shape (height, width, 3), uint8."""
            moving = drawing.moving_artists()
            for a in moving:
                a.set_animated(True)
            try:
                canvas = fig.canvas
                canvas.draw()  # the still parts only: animated artists are left out
                background = canvas.copy_from_bbox(fig.bbox)
                images = []
                for k in frames:
                    canvas.restore_region(background)
                    for a in self.draw(k):
                        drawing.ax.draw_artist(a)
                    images.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
            finally:
                for a in drawing.moving_artists():
                    a.set_animated(False)
            return images

    anim = CartPoleAnimation(fig, lambda k: anim.draw(k), frames=frames, interval=1000 * dt * stride, blit=False)
    return anim


def _check_animation(anim):
    from matplotlib.animation import Animation

    if not isinstance(anim, Animation):
        raise TypeError(f"anim must be a matplotlib Animation, got {type(anim).__name__}")


def save_gif(anim, path, fps=None) -> Path:
    """Write an animation to a GIF file with Pillow (no ffmpeg needed).

    Parameters
    ----------
    anim : matplotlib.animation.Animation
        For example from :func:`animate_cartpole`.
    path : str or os.PathLike
        Output file; must end in ``.gif``. Its folder must exist.
    fps : float, optional
        Frames per second; by default the animation's real-time rate.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from matplotlib.animation import PillowWriter

    _check_animation(anim)
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"path must end in .gif, got {str(path)!r}")
    if not path.parent.is_dir():
        raise ValueError(f"path's folder {str(path.parent)!r} does not exist")
    if fps is None:
        fps = 1000.0 / getattr(anim, "_interval", 50.0)
    fps = _positive(fps, "fps")
    anim.save(path, writer=PillowWriter(fps=fps))
    return path


def show_animation(anim, default_mode: str = "once"):
    """Embed an animation in a notebook (and in the built book) as JavaScript HTML.

    Parameters
    ----------
    anim : matplotlib.animation.Animation
    default_mode : {"once", "loop", "reflect"}
        What the player does at the end.

    Returns
    -------
    IPython.display.HTML
        Displaying it (the last expression of a cell) shows the player.
    """
    from IPython.display import HTML

    _check_animation(anim)
    if default_mode not in ("once", "loop", "reflect"):
        raise ValueError(f"default_mode must be 'once', 'loop' or 'reflect', got {default_mode!r}")
    frame_images = getattr(anim, "frame_images", None)
    if callable(frame_images):  # an animate_cartpole animation: blitted frames, one PNG each
        html = _jshtml(frame_images(), anim._fig, 1000.0 / anim._interval, default_mode)
    else:
        html = anim.to_jshtml(default_mode=default_mode)
    # matplotlib links Font Awesome 4 from a CDN; the book's theme bundles its
    # own Font Awesome, and the book must load nothing from outside.
    html = re.sub(r'<link rel="stylesheet"\s+href="https?://[^"]*">\s*', "", html)
    return HTML(html)


def _png(image) -> bytes:
    import io

    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(image).save(out, format="png", compress_level=3)
    return out.getvalue()


def _jshtml(images, fig, fps, default_mode) -> str:
    """matplotlib's JavaScript player (its HTMLWriter, frames embedded) around ready-made frames."""
    import tempfile

    from matplotlib.animation import HTMLWriter

    class _OnePNG:  # stands in for the figure while the writer "saves" one ready frame
        def __init__(self, png):
            self.png = png

        def savefig(self, f, **kwargs):
            f.write(self.png)

    writer = HTMLWriter(fps=fps, embed_frames=True, default_mode=default_mode)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "animation.html"
        writer.setup(fig, path, dpi=fig.dpi)
        for image in images:
            writer.fig = _OnePNG(_png(image))
            writer.grab_frame()
        writer.fig = fig
        writer.finish()
        return path.read_text(encoding="utf-8")
