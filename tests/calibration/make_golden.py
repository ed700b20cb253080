#!/usr/bin/python3
"""Golden values for tests/calibration and tests/eval from independent oracles.

Ledoit-Wolf (shrinkage, covariance, squared Mahalanobis), PCA + Ledoit-Wolf, the kNN distance
(PCA + NearestNeighbors) and AUROC come from scikit-learn; latent_std, l2/cosine to the mean and the PCA residual (SPE) from NumPy. Run with the system Python, which has
scikit-learn (python3-sklearn):

    /usr/bin/python3 tests/calibration/make_golden.py   # rewrites tests/calibration/golden.json
"""
import json
import os

import numpy as np
import sklearn
from sklearn.covariance import LedoitWolf
from sklearn.decomposition import PCA
from sklearn.metrics import roc_auc_score
from sklearn.neighbors import NearestNeighbors


def ledoit_wolf_case(name, x, queries):
    lw = LedoitWolf(assume_centered=False).fit(x)
    mean = x.mean(axis=0)
    diff = queries - mean
    cosine = 1.0 - (queries @ mean) / np.maximum(
        np.linalg.norm(queries, axis=1) * np.linalg.norm(mean), 1e-8)
    return {
        "name": name,
        "samples": x.tolist(),
        "queries": queries.tolist(),
        "shrinkage": float(lw.shrinkage_),
        "location": lw.location_.tolist(),
        "covariance": lw.covariance_.tolist(),
        "mahalanobis": lw.mahalanobis(queries).tolist(),  # squared distances
        "l2_to_mean": np.linalg.norm(diff, axis=1).tolist(),
        "cosine_to_mean": cosine.tolist(),
    }


def pca_case(name, x, queries, k):
    pca = PCA(n_components=k, svd_solver="full").fit(x)
    y = pca.transform(x)
    lw = LedoitWolf(assume_centered=False).fit(y)
    # SPE/Q: the squared norm of (I - V V^T)(z - mu), V = the k principal directions as columns.
    v = pca.components_.T
    centred = queries - x.mean(axis=0)
    residual = centred - centred @ v @ v.T
    return {
        "name": name,
        "samples": x.tolist(),
        "queries": queries.tolist(),
        "pca_dims": k,
        "shrinkage": float(lw.shrinkage_),
        "explained_variance": float(pca.explained_variance_ratio_.sum()),
        "mahalanobis": lw.mahalanobis(pca.transform(queries)).tolist(),
        "pca_residual": (residual ** 2).sum(axis=1).tolist(),
    }


def knn_case(name, x, queries, k, neighbours, video_rows):
    """The distance to the k-th nearest sample in the PCA subspace (k = `neighbours`), and for
    each video of `video_rows` (consecutive rows of x) its own rows' distances with that video
    left out of the bank. pca_dims 0: the full space, centred."""
    if k:
        pca = PCA(n_components=k, svd_solver="full").fit(x)
        project = pca.transform
    else:
        mean = x.mean(axis=0)
        project = lambda z: z - mean  # noqa: E731
    bank = project(x)
    knn = NearestNeighbors(n_neighbors=neighbours).fit(bank)
    leave_out = []
    first = 0
    for rows in video_rows:
        own = np.arange(first, first + rows)
        others = np.setdiff1d(np.arange(len(x)), own)
        nn = NearestNeighbors(n_neighbors=neighbours).fit(bank[others])
        leave_out.append(nn.kneighbors(bank[own])[0][:, -1].tolist())
        first += rows
    return {
        "name": name,
        "samples": x.tolist(),
        "queries": queries.tolist(),
        "pca_dims": k,
        "neighbours": neighbours,
        "video_rows": video_rows,
        "knn_distance": knn.kneighbors(project(queries))[0][:, -1].tolist(),
        "leave_out": leave_out,
    }


def latent_std_case(z, window):
    t = z.shape[0]
    flat = z.reshape(t, -1)
    out = []
    for pair in range(t - 1):
        last = pair + 1
        first = max(0, last + 1 - window)
        out.append(float(flat[first:last + 1].std(axis=0, ddof=0).mean()))
    return {"latents": z.tolist(), "window": window, "scores": out}


def main():
    rng = np.random.default_rng(20240611)
    cases = []
    # Correlated Gaussian, more samples than dims.
    a = rng.normal(size=(5, 5))
    x = rng.normal(size=(40, 5)) @ a + np.array([1.0, -2.0, 0.5, 3.0, 0.0])
    cases.append(ledoit_wolf_case("correlated_40x5", x, rng.normal(size=(6, 5)) @ a))
    # More dims than samples: heavy shrinkage.
    x = rng.normal(size=(8, 12)) * np.linspace(0.5, 3.0, 12)
    cases.append(ledoit_wolf_case("wide_8x12", x, rng.normal(size=(4, 12))))
    # Features on very different scales (as the frame-statistics baseline has).
    x = rng.normal(size=(50, 4)) * np.array([0.01, 0.1, 1.0, 5.0]) + np.array([0.5, 0.2, 6.0, 0.0])
    cases.append(ledoit_wolf_case("scales_50x4", x, x[:5] + 0.05))
    # One feature: sklearn returns shrinkage 0.
    x = rng.normal(size=(30, 1)) * 2.0 + 1.0
    cases.append(ledoit_wolf_case("single_30x1", x, np.array([[0.0], [1.0], [5.0]])))

    # Low rank + noise with a clear spectral gap, so the 3-dim subspace is well defined.
    basis = np.linalg.qr(rng.normal(size=(10, 3)))[0]
    x = (rng.normal(size=(60, 3)) * np.array([6.0, 4.0, 2.5])) @ basis.T
    x += 0.1 * rng.normal(size=(60, 10)) + 2.0
    queries = (rng.normal(size=(5, 3)) * 4.0) @ basis.T + 0.1 * rng.normal(size=(5, 10)) + 2.0
    pca = pca_case("lowrank_60x10_k3", x, queries, 3)
    # More dims than samples (latents are wide): the N x N Gram path.
    basis = np.linalg.qr(rng.normal(size=(40, 4)))[0]
    x = (rng.normal(size=(15, 4)) * np.array([8.0, 5.0, 3.0, 2.0])) @ basis.T
    x += 0.05 * rng.normal(size=(15, 40)) - 1.0
    queries = (rng.normal(size=(4, 4)) * 4.0) @ basis.T + 0.05 * rng.normal(size=(4, 40)) - 1.0
    pca_wide = pca_case("lowrank_15x40_k4", x, queries, 4)

    auroc = []
    for name, n_neg, n_pos, shift, decimals in [
        ("separated", 20, 15, 2.0, 6),
        ("overlapping_ties", 25, 30, 0.4, 1),
        ("heavy_ties", 12, 9, 0.0, 0),
    ]:
        neg = np.round(rng.normal(size=n_neg), decimals)
        pos = np.round(rng.normal(size=n_pos) + shift, decimals)
        labels = np.r_[np.zeros(n_neg), np.ones(n_pos)]
        auroc.append({
            "name": name,
            "negatives": neg.tolist(),
            "positives": pos.tolist(),
            "auroc": float(roc_auc_score(labels, np.r_[neg, pos])),
        })

    z = rng.normal(size=(7, 2, 2, 3))
    knn = [
        knn_case("lowrank_60x10_k3", np.array(pca["samples"]), np.array(pca["queries"]), 3, 4,
                 [20, 25, 15]),
        knn_case("lowrank_15x40_k4", np.array(pca_wide["samples"]),
                 np.array(pca_wide["queries"]), 4, 2, [5, 5, 5]),
        knn_case("correlated_40x5_full", np.array(cases[0]["samples"]),
                 np.array(cases[0]["queries"]), 0, 3, [10, 30]),
    ]
    golden = {
        "generator": "tests/calibration/make_golden.py",
        "sklearn_version": sklearn.__version__,
        "numpy_version": np.__version__,
        "ledoit_wolf": cases,
        "pca_ledoit_wolf": pca,
        "pca_ledoit_wolf_wide": pca_wide,
        "auroc": auroc,
        "latent_std": latent_std_case(z, 3),
        "knn_distance": knn,
    }
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden.json")
    with open(out + ".tmp", "w") as f:
        json.dump(golden, f, indent=1)
        f.write("\n")
    os.replace(out + ".tmp", out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
