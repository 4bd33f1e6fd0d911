#!/usr/bin/env python3
"""Times scipy's CubicSpline(bc_type="natural") on the inputs of benches/spline.rs (CSI-P-T08/T09).

The peer figure for docs/performance.md: run this right after `cargo bench --bench spline` on the same
machine. The inputs are generated with the same seeded SplitMix64 generator as the Rust bench, so both
solve exactly the same systems. scipy is optional: it is installed with pip if missing, and the script
exits with a message (status 0) when that is impossible.

Usage: python3 benches/spline_scipy.py
"""
import subprocess
import sys
import timeit

MASK = (1 << 64) - 1


class SplitMix:
    """SplitMix64, bit-identical to the generator in benches/spline.rs."""

    def __init__(self, seed):
        self.state = seed & MASK

    def next(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def unit(self):
        return (self.next() >> 11) / float(1 << 53)


def float_points(n):
    """CSI-P-T08 input: increasing x with gaps in [0.01, 1.01), y in [-100, 100)."""
    rng = SplitMix(8)
    xs, ys, x = [], [], 0.0
    for _ in range(n):
        x += 0.01 + rng.unit()
        xs.append(x)
        ys.append(200.0 * rng.unit() - 100.0)
    return xs, ys


def integer_points(n):
    """CSI-P-T09 input: increasing integer x with gaps 1..3, integer y in [-1000, 1000]."""
    rng = SplitMix(9)
    xs, ys, x = [], [], 0
    for _ in range(n):
        x += 1 + rng.next() % 3
        xs.append(float(x))
        ys.append(float(rng.next() % 2001) - 1000.0)
    return xs, ys


def ensure_scipy():
    try:
        import scipy  # noqa: F401
        return True
    except ImportError:
        pass
    print("scipy not found; installing it with pip ...", file=sys.stderr)
    result = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "scipy"])
    if result.returncode != 0:
        print("skipping the scipy comparison: `pip install scipy` failed", file=sys.stderr)
        return False
    return True


def main():
    if not ensure_scipy():
        return 0
    import numpy as np
    import scipy
    from scipy.interpolate import CubicSpline

    print(f"scipy {scipy.__version__}, numpy {np.__version__}, python {sys.version.split()[0]}")
    print(f"{'input':<10} {'n':>7} {'best of 7':>14} {'median of 7':>14}")
    for name, make in (("float", float_points), ("integer", integer_points)):
        for n in (10, 100, 1_000, 10_000, 100_000):
            xs, ys = make(n)
            x, y = np.array(xs), np.array(ys)
            runs = max(3, min(2000, 200_000 // n))
            timer = timeit.Timer(lambda: CubicSpline(x, y, bc_type="natural"))
            best = sorted(timer.repeat(repeat=7, number=runs))
            median = best[len(best) // 2] / runs
            print(f"{name:<10} {n:>7} {best[0] / runs * 1e6:>11.2f} µs {median * 1e6:>11.2f} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
