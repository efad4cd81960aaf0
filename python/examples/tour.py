#!/usr/bin/env python3
"""A tour of `import posemap`: load clips, train, plot the latent space and
the pose maps (if matplotlib is installed), query, synthesise and write BVH.

    PYTHONPATH=build/python python3 python/examples/tour.py [CLIP.bvh ...] [-o OUT_DIR]

Without clips it uses the built-in samples (walk, jump down, ladder climb).
"""

import argparse
import os
import time

import posemap


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("clips", nargs="*", help="BVH clips on one skeleton (default: the built-in samples)")
    ap.add_argument("-o", "--output", default="tour-out", help="folder for the BVH and the figures")
    ap.add_argument("--iterations", type=int, default=200)
    a = ap.parse_args()
    os.makedirs(a.output, exist_ok=True)

    clips = [posemap.read_bvh(p) for p in a.clips] if a.clips else posemap.sample_clips()
    for c in clips:
        print(f"{c.name}: {c.frames.shape[0]} frames x {c.frames.shape[1]} channels, {len(c.skeleton)} joints")

    t0 = time.perf_counter()

    def progress(iteration, objective):  # return False to stop; Ctrl-C raises KeyboardInterrupt (e.model kept)
        if iteration % 50 == 0:
            print(f"  iteration {iteration}: objective {objective:.6g}")
        return True

    model = posemap.train(clips, iterations=a.iterations, callback=progress)
    t = model.training
    print(f"trained a {model.kind} model in {time.perf_counter() - t0:.1f} s: objective {t['objective']:.6g} "
          f"after {t['iterations']} iterations; latent {model.latent.shape}")
    model.save(os.path.join(a.output, "model.json"))  # the CLI reads it: posemap maps tour-out/model.json ...

    m = posemap.maps(model, grid=60)
    print(f"pose maps: {m['b'].shape} over the box {tuple(round(v, 3) for v in m['box'])}")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        model.plot_latent()
        plt.savefig(os.path.join(a.output, "latent.png"), dpi=100)
        posemap.plot_maps(m)
        plt.savefig(os.path.join(a.output, "maps.png"), dpi=100)
        print(f"wrote {a.output}/latent.png and {a.output}/maps.png")
    except ImportError:
        print("matplotlib is not installed: no figures")

    answer = posemap.query(model, "L0,L0,L0,L0,L4", grid=60)
    best = (answer.get("candidates") or answer.get("nearest") or [None])[0]
    print(f"query body=L4: {answer['message']}")

    keys = [f"frame:{clips[0].name}:0"]
    if best is not None:
        keys.append(f"x:{best['x'][0]},{best['x'][1]}")
    keys.append(f"frame:{clips[-1].name}:{len(clips[-1]) // 2}")
    clip, report = posemap.synth(model, keys, name="tour")
    out = os.path.join(a.output, "tour.bvh")
    posemap.write_bvh(clip, out)
    print(f"synthesised {report['frames']} frames through {len(keys)} keys: wrote {out}")

    X, var = model.infer_new(clip)
    print(f"its frames back in the latent space: mean variance {var.mean():.4g}")
    print(f"metrics: {sorted(posemap.metrics(clip, clips))[:6]} ...")


if __name__ == "__main__":
    main()
