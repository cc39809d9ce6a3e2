"""Long calls release the GIL: another Python thread keeps running while maghead computes."""
import threading
import time

import numpy as np

import maghead


def loop_rate(seconds=0.1):
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += 1
    return n / seconds


def progress_during(fn):
    """(iterations of a Python loop while fn runs on another thread, fn's duration)."""
    done = threading.Event()
    elapsed = []

    def work():
        t0 = time.perf_counter()
        fn()
        elapsed.append(time.perf_counter() - t0)
        done.set()

    th = threading.Thread(target=work)
    n = 0
    th.start()
    while not done.is_set():
        n += 1
    th.join()
    return n, elapsed[0]


def check(fn):
    rate = loop_rate()
    n, t = progress_during(fn)
    # With the GIL held through the C++ part, the loop could run only during the few milliseconds of Python around
    # it (and at most once per 5 ms switch interval); released, it runs for most of the call. A tenth of the
    # undisturbed rate leaves room for a loaded machine (the two threads may share one core).
    assert n > 0.1 * rate * t, (n, rate, t)


def test_heading_releases_the_gil():
    rng = np.random.default_rng(0)
    m = rng.normal(0, 30, (2_000_000, 3))
    f = rng.normal(0, 1, (2_000_000, 3)) + [0, 0, -9.8]
    check(lambda: maghead.heading(m, f))


def test_field_releases_the_gil():
    rng = np.random.default_rng(1)
    lat, lon = rng.uniform(-80, 80, 200_000), rng.uniform(-180, 180, 200_000)
    check(lambda: maghead.field(lat, lon, 0.0, 2026.0))
