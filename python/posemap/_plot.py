"""Plots in GPy's habit (model.plot_latent(), plot_maps(...)).

matplotlib is imported only when a plot is drawn, so that `import posemap`
never needs it.
"""

import numpy as np


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # optional dependency: say which package gives it
        raise ImportError("posemap's plots need matplotlib (Debian: apt-get install python3-matplotlib)") from e
    return plt


def plot_latent(model, ax=None, grid=80, margin=0.05):
    """The latent picture: h(x) as a heat map with the training points by clip.

    Returns the matplotlib Axes.  Needs a 2-D latent space.
    """
    plt = _pyplot()
    X = model.latent
    if X.shape[1] != 2:
        raise ValueError(f"plot_latent draws a 2-D latent space; this model has {X.shape[1]} dimensions")
    lo, hi = X.min(axis=0), X.max(axis=0)
    pad = (hi - lo) * margin
    lo, hi = lo - pad, hi + pad
    xs, ys = np.linspace(lo[0], hi[0], grid), np.linspace(lo[1], hi[1], grid)
    gx, gy = np.meshgrid(xs, ys)
    h = model.height(np.column_stack([gx.ravel(), gy.ravel()])).reshape(grid, grid)
    if ax is None:
        ax = plt.figure(figsize=(6, 5)).gca()
    im = ax.imshow(h, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), cmap="gray", aspect="auto")
    ax.figure.colorbar(im, ax=ax, label="h(x)")
    for s in model.segments:
        pts = X[s["first_row"]:s["first_row"] + s["rows"]]
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=3, label=s["name"])
    ax.set_xlabel("x1")
    ax.set_ylabel("x2")
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_maps(pose_maps, axes=None, what="b"):
    """The five pose maps of posemap.maps() side by side ('b', 'level' or 'd').

    Returns the list of Axes.
    """
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(1, 5, figsize=(16, 3.4))
    x0, x1, y0, y1 = pose_maps["box"]
    for ax, part, values in zip(axes, pose_maps["parts"], pose_maps[what]):
        ax.imshow(values, origin="lower", extent=(x0, x1, y0, y1), cmap="gray", aspect="auto")
        ax.set_title(part.replace("_", " "))
        ax.set_xticks([])
        ax.set_yticks([])
    return list(axes)
