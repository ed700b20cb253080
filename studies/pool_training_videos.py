#!/usr/bin/python3
"""A manifest with more training videos, for the pooled ablation variants (studies/ablation.sh).

    studies/pool_training_videos.py DATA SELECT [MORE ...] OUT

Writes OUT/manifest.yaml: every video of DATA/manifest.yaml as it is (its train, val, calib and
test splits unchanged), plus the success and failure videos of the train, val and calib splits
of SELECT/manifest.yaml (a data set of the same simulator with another seed), moved to the train
split, their ids prefixed with "<SELECT folder name>_" so that they do not collide with DATA's in
the latent cache. SELECT's test videos are left out: the ablation classifies them. Each further
data set MORE adds its train, val and calib videos the same way. A manifest's paths must stay
inside its folder, so OUT holds links, OUT/data → DATA, OUT/selection → SELECT and OUT/selection2, … →
MORE, and the paths go through them.
Reads and writes the manifests with studies/wmfc_outputs.py (python3-yaml).
"""
import os
import sys

from wmfc_outputs import DataError, read_manifest, write_manifest


def moved(video, link, id_prefix="", split=None):
    """The video as OUT's manifest lists it: its path through `link`, its id prefixed, its split
    replaced when `split` is given."""
    out = dict(video, id=id_prefix + video["id"], path=f"{link}/{video['path']}")
    if split is not None:
        out["split"] = split
    return out


def main(argv):
    if len(argv) < 4:
        sys.exit(__doc__)
    data, *selections, out = (os.path.abspath(a) for a in argv[1:])
    try:
        videos = [moved(v, "data") for v in read_manifest(os.path.join(data, "manifest.yaml"))]
        links = ["selection"] + [f"selection{i}" for i in range(2, len(selections) + 1)]
        pooled = []
        for link, select in zip(links, selections):
            prefix = os.path.basename(select.rstrip("/")) + "_"
            more = [moved(v, link, prefix, "train")
                    for v in read_manifest(os.path.join(select, "manifest.yaml"))
                    if v["split"] in ("train", "val", "calib")
                    and v["class"] in ("success", "failure")]
            if not more:
                sys.exit(f"{select}/manifest.yaml: no train, val or calib videos")
            pooled += more
        os.makedirs(out, exist_ok=True)
        for link, target in [("data", data)] + list(zip(links, selections)):
            path = os.path.join(out, link)
            if os.path.islink(path):
                os.remove(path)
            os.symlink(os.path.relpath(target, out), path)
        target = os.path.join(out, "manifest.yaml")
        write_manifest(target, videos + pooled)
    except DataError as e:
        sys.exit(f"pool_training_videos: {e}")
    count = {c: sum(v["class"] == c for v in pooled) for c in ("success", "failure")}
    print(f"{target}: {len(pooled)} more training videos "
          f"({count['success']} success, {count['failure']} failure)", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv)
