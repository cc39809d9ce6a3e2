#!/usr/bin/env python3
"""Speed of the maghead Python package against what a Python user would write instead, in the same process.

  1. maghead.heading on 1 million samples vs the plain numpy expression of levelling (Groves eq. 5.101) +
     eq. (6.6) + wrap to [0, 360)                                     target: maghead at least 2x faster
  2. maghead.field on 100 000 points vs a loop over the scalar call  target: at least 10x faster
  3. one sample through maghead.HeadingPipeline.update              target: under 5 us
     (also shown: maghead.heading on a (1, 3) array, a new pipeline and nine arrays per call)

Medians of repeated runs, the peer run interleaved with maghead. Run from the build tree:
  PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--quick]
Exits 1 when a target is missed.
"""
import argparse
import os
import statistics
import sys
import time

import numpy as np

import maghead


def numpy_heading_deg(m, f):
    """What a numpy user writes: levelling from the accelerometer, eq. (6.6), wrap to [0, 360)."""
    roll = np.arctan2(-f[:, 1], -f[:, 2])
    pitch = np.arctan2(f[:, 0], np.hypot(f[:, 1], f[:, 2]))
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    y = -m[:, 1] * cr + m[:, 2] * sr
    x = m[:, 0] * cp + m[:, 1] * sr * sp + m[:, 2] * cr * sp
    return np.degrees(np.arctan2(y, x)) % 360.0


def timed(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def interleaved(a, b, repeats):
    ta, tb = [], []
    for _ in range(repeats):
        ta += timed(a, 1)
        tb += timed(b, 1)
    return statistics.median(ta), statistics.median(tb)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    args = ap.parse_args()
    reps = 3 if args.quick else 9
    rng = np.random.default_rng(1)
    ok = True
    print(f"maghead {maghead.__version__}, numpy {np.__version__}, Python {sys.version.split()[0]}, "
          f"{os.cpu_count()} CPUs; medians of {reps} runs")

    # 1. heading, 1e6 samples
    n = 1_000_000
    m = rng.normal(0, 30, (n, 3))
    f = rng.normal(0, 1, (n, 3)) + [0.0, 0.0, -9.8]
    r = maghead.heading(m, f)
    diff = (r["magnetic_heading_deg"] - numpy_heading_deg(m, f) + 180) % 360 - 180
    assert np.max(np.abs(diff)) < 1e-8, "the two computations disagree"
    t_mh, t_np = interleaved(lambda: maghead.heading(m, f), lambda: numpy_heading_deg(m, f), reps)
    ratio = t_np / t_mh
    ok &= ratio >= 2.0
    print(f"heading, {n} samples:  maghead.heading {t_mh * 1e3:8.1f} ms ({t_mh / n * 1e9:5.1f} ns/sample)   "
          f"numpy expression {t_np * 1e3:8.1f} ms   -> {ratio:5.2f}x  (target >= 2x, flags and field checks "
          f"included on maghead's side only)")

    # 2. field, 1e5 points
    n = 100_000
    lat = rng.uniform(-89, 89, n)
    lon = rng.uniform(-180, 180, n)
    h = rng.uniform(0, 10, n)
    date = 2026.5
    batch = maghead.field(lat, lon, h, date)
    one = maghead.field(lat[5], lon[5], h[5], date)
    assert one["D_deg"] == batch["D_deg"][5]

    def loop():
        return [maghead.field(float(a), float(b), float(c), date)["D_deg"] for a, b, c in zip(lat, lon, h)]

    loop_reps = 1 if args.quick else 3
    t_batch, t_loop = interleaved(lambda: maghead.field(lat, lon, h, date), loop, loop_reps)
    ratio = t_loop / t_batch
    ok &= ratio >= 10.0
    print(f"field, {n} points:     maghead.field(arrays) {t_batch * 1e3:8.1f} ms ({t_batch / n * 1e9:6.0f} ns/point)"
          f"   loop of scalar calls {t_loop * 1e3:8.1f} ms ({t_loop / n * 1e6:5.1f} us/call)   -> {ratio:5.1f}x "
          f"(target >= 10x)")

    # 3. one sample: the streaming pipeline (the API for a real-time loop: it keeps the state between samples) and
    # maghead.heading on a (1, 3) array (a new pipeline per call, nine arrays returned)
    m1 = np.array([20.0, 1.0, 40.0])
    f1 = np.array([0.1, -0.2, -9.8])
    stream = maghead.HeadingPipeline()
    m2, f2 = m1[None, :], f1[None, :]
    calls = 20000

    def per_call(fn):
        per = []
        for _ in range(reps):
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            per.append((time.perf_counter() - t0) / calls)
        return statistics.median(per)

    t_stream = per_call(lambda: stream.update(m1, f1))
    t_batch1 = per_call(lambda: maghead.heading(m2, f2))
    t_empty = per_call(lambda: maghead.flag_names(0))
    ok &= t_stream < 5e-6
    print(f"one sample:            HeadingPipeline.update {t_stream * 1e6:5.2f} us per call (target < 5 us);   "
          f"maghead.heading on a (1, 3) array {t_batch1 * 1e6:5.2f} us;   for scale, a trivial package call "
          f"(flag_names(0)) {t_empty * 1e6:5.2f} us")
    print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
