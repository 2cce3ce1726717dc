"""Embedding a cart-pole animation in a page: show_animation against matplotlib's to_jshtml.

Both make the same JavaScript player with one PNG per frame. matplotlib redraws the
whole figure twice per frame; show_animation draws the still parts once and then
only the moving artists (blitting). Reported: seconds for a 100-frame animation,
best of 3, and the ratio, measured in the same process.
"""

import time

import numpy as np

from cartpole_course import animate_cartpole, show_animation


def trajectory(T=500):
    s = np.zeros((T, 4))
    s[:, 0] = np.linspace(-1.0, 1.0, T)
    s[:, 2] = np.linspace(0.0, 3.0, T)
    return s, np.sin(np.arange(T - 1))


def best(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    states, forces = trajectory()
    ref = best(lambda: animate_cartpole(states, forces=forces, max_frames=100).to_jshtml())
    ours = best(lambda: show_animation(animate_cartpole(states, forces=forces, max_frames=100)))
    print(f"100 frames, 480 x 200 px: to_jshtml {ref:.2f} s, show_animation {ours:.2f} s, "
          f"ratio {ref / ours:.1f}x")


if __name__ == "__main__":
    main()
