#!/usr/bin/python3
"""What the decision rule allows a perfect detector: the chance that a class's accuracy reaches a
target when the other model's detector never errs (docs/results.md, "The bar and the coverage").

    studies/coverage_ceiling.py [CLASS:N_CALIB:N_TEST ...] [--quantiles 0.9 0.95] [--target 0.9]

A success video is classified success only when it stays inside the success band, D_s = 0 (and
the failure detector fires); likewise a failure video must stay inside the failure band. With
the paper's rule (eta = the ceil(n q)-th of n calibration maxima) and exchangeable trajectories,
a test video stays inside with probability C, where C ~ Beta(k, n + 1 - k) is the same for all
test videos of the class (they share the calibration set), so the number inside is
Beta-Binomial(n_test, k, n + 1 - k). Printed per class and level: k, the mean coverage k/(n+1),
and P(accuracy >= target). Default classes: the paper's split (success 45 calibration / 45 test,
failure 37 / 37). Standard library only.
"""
import argparse
import math


def log_beta(a, b):
    return math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)


def beta_binomial_pmf(x, n, a, b):
    log_choose = math.lgamma(n + 1) - math.lgamma(x + 1) - math.lgamma(n - x + 1)
    return math.exp(log_choose + log_beta(x + a, n - x + b) - log_beta(a, b))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("classes", nargs="*", default=["success:45:45", "failure:37:37"],
                        help="CLASS:N_CALIB:N_TEST")
    parser.add_argument("--quantiles", type=float, nargs="+", default=[0.90, 0.95])
    parser.add_argument("--target", type=float, default=0.90)
    args = parser.parse_args()
    print("| class | n calib | n test | q | k = ceil(n q) | mean coverage k/(n+1) "
          f"| P(accuracy >= {args.target:.2f}) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for spec in args.classes:
        name, n_calib, n_test = spec.split(":")
        n_calib, n_test = int(n_calib), int(n_test)
        for q in args.quantiles:
            k = min(n_calib, math.ceil(n_calib * q - 1e-9))
            need = math.ceil(args.target * n_test - 1e-9)
            a, b = k, n_calib + 1 - k
            p = sum(beta_binomial_pmf(x, n_test, a, b) for x in range(need, n_test + 1))
            print(f"| {name} | {n_calib} | {n_test} | {q:.2f} | {k} | {k / (n_calib + 1):.3f} "
                  f"| {p:.3f} |")


if __name__ == "__main__":
    main()
