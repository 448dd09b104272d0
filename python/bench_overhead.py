"""What a Python call adds to a solve, and what a field costs to hand back.

    python python/bench_overhead.py      # after `pip install ./python`

Per method: the median wall time of `demhom.solve(...)` from Python, the median time of
the solve itself as the library reports it (`seconds`), and the median of their difference call by call (the
overhead: the settings parsed by the command line's parser, the method built, the cell
checked, the JSON line made and read). Then the FFT field at N = 256 ... 1024: the wall
time of `demhom.fields` against the solve's own time, and whether the array shares the
library's buffer.
"""

import statistics
import time

import numpy as np

import demhom


def timed(call, repeat):
    """Medians of the wall time, the solve time and, call by call, their difference."""
    walls, solves, overheads = [], [], []
    for _ in range(repeat):
        started = time.perf_counter()
        lines = call()
        walls.append(time.perf_counter() - started)
        solves.append(sum(line["seconds"] for line in lines))
        overheads.append(walls[-1] - solves[-1])
    return statistics.median(walls), statistics.median(solves), statistics.median(overheads)


CASES = [
    ("hashin, 1 contrast", lambda: demhom.solve("thermal", "hashin", 10), 2000),
    ("hashin, 13 contrasts", lambda: demhom.solve("thermal", "hashin"), 500),
    ("rayleigh square f=0.5", lambda: demhom.solve("thermal", "rayleigh", 10, demhom.square_array(0.5)), 500),
    ("fft N=64", lambda: demhom.solve("thermal", "fft", 10, resolution=64), 200),
    ("fft N=256", lambda: demhom.solve("thermal", "fft", 10, resolution=256), 30),
]

print(f"{'call':26} {'wall median (ms)':>17} {'solve median (ms)':>18} {'overhead (ms)':>14}")
for name, call, repeat in CASES:
    call()  # warm: plans, caches
    wall, solve, overhead = timed(call, repeat)
    print(f"{name:26} {wall * 1e3:17.4f} {solve * 1e3:18.4f} {overhead * 1e3:14.4f}")

if hasattr(demhom, "fields"):
    print(f"\n{'FFT field':26} {'wall median (s)':>17} {'solve (s)':>18} {'shares buffer':>14}")
    for n in (256, 512, 1024):
        walls, solves = [], []
        for _ in range(3):
            started = time.perf_counter()
            (line,) = demhom.solve("thermal", "fft", 10, resolution=n)
            solves.append(time.perf_counter() - started)
            started = time.perf_counter()
            fields = demhom.fields("thermal", "fft", 10, resolution=n)
            walls.append(time.perf_counter() - started)
        data = fields[0]["data"]
        owned_by_library = data.base is not None and not isinstance(data.base, np.ndarray)
        print(
            f"{'N=' + str(n) + ' ' + str(data.shape):26} {statistics.median(walls):17.4f} "
            f"{statistics.median(solves):18.4f} {str(owned_by_library):>14}"
        )
