"""posemap: motion-capture clips in a Scaled GPLVM latent space.

Load BVH clips, embed them in a latent space (the Scaled GPLVM of Grochow et
al. 2004, dense or sparse, with optional back-constraints and GPDM dynamics),
draw the five pose maps, answer target-pose queries and synthesise new BVH
motion -- the library behind the `posemap` command, with numpy arrays.

    import posemap
    clips = posemap.sample_clips()                 # or posemap.read_bvh("walk.bvh")
    model = posemap.train(clips, iterations=200)   # posemap.Model
    m = posemap.maps(model, grid=60)               # d, b, level, height + box
    answer = posemap.query(model, "L0,L0,L0,L0,L4")
    clip, report = posemap.synth(model, ["frame:walk:0", "frame:jump_down:40"])
    posemap.write_bvh(clip, "out.bvh")

Functions: read_bvh, parse_bvh, write_bvh, format_bvh, sample_clips, train,
maps, query, synth, metrics; classes Clip, Skeleton, Model; errors raise
posemap.Error (a RuntimeError and a ValueError) with the CLI's message.
Plots (matplotlib, optional): Model.plot_latent(), plot_maps().
"""

from ._posemap import (  # noqa: F401  (the compiled core)
    Clip,
    Error,
    Model,
    Skeleton,
    format_bvh,
    maps,
    metrics,
    parse_bvh,
    query,
    read_bvh,
    sample_clips,
    synth,
    train,
    write_bvh,
    __version__,
)
from ._plot import plot_latent, plot_maps  # noqa: F401

__all__ = [
    "Clip", "Error", "Model", "Skeleton", "format_bvh", "maps", "metrics", "parse_bvh", "query",
    "read_bvh", "sample_clips", "synth", "train", "write_bvh", "plot_latent", "plot_maps",
]

# GPy's habit: model.plot_latent().
Model.plot_latent = plot_latent
