"""The Python package against the command line and against exact facts.

Run from the repository: ``make test-python`` (builds the package into a virtual
environment and runs these tests). The command line is ``$DEMHOM_BIN`` (the Makefile sets
it), else the release binary in the target folder cargo reports (``cargo metadata``:
``CARGO_TARGET_DIR`` and cargo's configuration included).
"""

import json
import math
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import demhom

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def cargo_binary():
    """The release binary where cargo builds it, built first if it is not there."""
    metadata = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=REPO, check=True, capture_output=True, text=True,
    )
    path = os.path.join(json.loads(metadata.stdout)["target_directory"], "release", "demhom")
    if not os.path.isfile(path):
        subprocess.run(["cargo", "build", "--release", "--bin", "demhom"], cwd=REPO, check=True)
    return path


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt for the test, also when the runner was started
    with SIGINT ignored (a background job of a non-interactive shell), where Python
    leaves it ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="session")
def cli():
    binary = os.environ.get("DEMHOM_BIN") or cargo_binary()
    if not os.path.isfile(binary):
        pytest.fail(f"DEMHOM_BIN={binary} is not a file")

    def run(*args):
        done = subprocess.run([binary, *args, "--format", "json"], capture_output=True, text=True)
        return done.returncode, [json.loads(l) for l in done.stdout.splitlines()], done.stderr

    return run


def without_time(line):
    line = dict(line)
    line.pop("seconds")
    if line.get("contrast") == "inf":
        line["contrast"] = math.inf
    return line


# (problem, method, contrasts, microstructure, python settings, CLI options)
SAME_CASES = [
    ("thermal", "hashin", [0.01, 10, math.inf], None, {}, []),
    ("thermal", "rayleigh", [0.1, 10], ("hexagonal", 0.5), {}, []),
    ("thermal", "fft", [10], ("square-array", 0.3), {"resolution": 64}, ["--resolution", "64"]),
    ("shear", "fft", [0.1], ("hexagonal", 0.4), {"resolution": 32}, ["--resolution", "32"]),
    ("tension", "fem-periodic", [5], None, {"mesh_n": 20}, ["--mesh-n", "20"]),
    (
        "thermal",
        "dem",
        [0.01, 100],
        None,
        {"particles": 300, "seed": 3},
        ["--particles", "300", "--seed", "3"],
    ),
    (
        "shear",
        "dem",
        [10],
        None,
        {"particles": 300, "boundary": "periodic"},
        ["--particles", "300", "--boundary", "periodic"],
    ),
    ("thermal", "dem", [0.1], None, {"particles": 200, "seeds": [1, 2]}, ["--particles", "200", "--seeds", "1,2"]),
]


def cell_of(spec):
    if spec is None:
        return None, []
    kind, fraction = spec
    make = {"hexagonal": demhom.hexagonal_array, "square-array": demhom.square_array}[kind]
    return make(fraction), ["--microstructure", kind, "--fraction", str(fraction)]


@pytest.mark.parametrize("problem,method,contrasts,spec,settings,options", SAME_CASES)
def test_values_equal_the_cli_json_bit_for_bit(cli, problem, method, contrasts, spec, settings, options):
    cell, cell_options = cell_of(spec)
    lines = demhom.solve(problem, method, contrasts, cell, **settings)
    command = ["thermal"] if problem == "thermal" else ["elastic", "--test", problem]
    contrast = ",".join("inf" if c == math.inf else repr(c) for c in contrasts)
    code, expected, err = cli(*command, "--method", method, "--contrast", contrast, *cell_options, *options)
    assert code == 0, err
    assert len(lines) == len(expected) > 0
    for got, want in zip(lines, expected):
        # Every key, every float exactly (== on floats is bit equality here: no NaN).
        assert without_time(got) == without_time(want)


def test_image_round_trips_into_the_fft_value_of_the_built_in_geometry():
    n = 64
    for cell in (demhom.square_array(0.4), demhom.hexagonal_array(0.5)):
        pixels = cell.pixelate(n)
        assert pixels.shape[1] == n and abs(pixels.shape[0] - n * cell.ly / cell.lx) < 2
        from_image = demhom.image(pixels, cell.lx, cell.ly)
        assert abs(from_image.fraction - np.mean(pixels)) < 1e-15
        for problem in ("thermal", "shear"):
            built_in = demhom.solve(problem, "fft", 10, cell, resolution=n, fft={"full_tensor": True})[0]
            imaged = demhom.solve(problem, "fft", 10, from_image, resolution=n, fft={"full_tensor": True})[0]
            # Centre pixels of the circles are the image's pixels: the same pixel map.
            assert imaged["value"] == pytest.approx(built_in["value"], rel=1e-12, abs=0)
            assert np.allclose(imaged["tensor"], built_in["tensor"], rtol=0, atol=1e-12)


def test_image_rows_run_top_down():
    # Two unequal fibres on a diagonal: flipping the image upside down flips the sign of
    # the off-diagonal conductivity, so a wrong row order cannot pass.
    side, n = 1.0, 64
    centres = np.array([[0.25, 0.25], [0.68, 0.62]])
    radii = np.array([0.15, 0.22])
    fibres = demhom.circles(centres, radii, side)
    x = (np.arange(n) + 0.5) / n * side
    y_top_down = (n - 1 - np.arange(n) + 0.5) / n * side
    X, Y = np.meshgrid(x, y_top_down)
    inside = np.zeros((n, n), dtype=bool)
    for (cx, cy), r in zip(centres, radii):
        inside |= (X - cx) ** 2 + (Y - cy) ** 2 <= r * r
    assert np.array_equal(inside, fibres.pixelate(n) == 1)
    a = demhom.solve("thermal", "fft", 10, fibres, resolution=n)[0]["tensor"]
    b = demhom.solve("thermal", "fft", 10, demhom.image(inside, pixel_size=side / n), resolution=n)[0]["tensor"]
    assert abs(a[0][1]) > 1e-3
    assert np.allclose(a, b, rtol=0, atol=1e-12)


def test_bad_input_raises_value_error_with_the_cli_message(cli):
    cases = [
        (dict(problem="thermal", method="bogus"), ["thermal", "--method", "bogus"]),
        (dict(problem="thermal", method="fft", microstructure="square-array", fraction=0.9),
         ["thermal", "--method", "fft", "--microstructure", "square-array", "--fraction", "0.9"]),
        (dict(problem="thermal", method="dem", particles=2), ["thermal", "--method", "dem", "--particles", "2"]),
    ]
    for kwargs, argv in cases:
        with pytest.raises(ValueError) as raised:
            demhom.solve(contrast=10, **kwargs)
        code, _, err = cli(*argv, "--contrast", "10")
        assert code != 0
        message = err.strip().splitlines()[-1]
        assert message == "error: " + str(raised.value)


def test_invalid_settings_and_microstructures_raise_value_error():
    with pytest.raises(ValueError, match="unexpected argument '--partcles'"):
        demhom.solve("thermal", "dem", 1, partcles=200)
    with pytest.raises(ValueError, match="unknown field `partcles`"):
        demhom.solve("thermal", "dem", 1, packing={"partcles": 200})
    with pytest.raises(ValueError, match="problem 'heat'"):
        demhom.solve("heat", "hashin", 1)
    with pytest.raises(ValueError, match="overlap"):
        demhom.circles([[0.5, 0.5], [0.55, 0.5]], 0.1, 1.0)
    with pytest.raises(ValueError):
        demhom.square_array(0.9)
    with pytest.raises(ValueError):
        demhom.solve("thermal", "hashin", -1)


def test_a_solver_that_does_not_converge_raises_a_runtime_error():
    with pytest.raises(demhom.NotConvergedError) as raised:
        demhom.solve("thermal", "fft", 100, resolution=32, fft={"max_iterations": 2})
    assert isinstance(raised.value, RuntimeError)
    assert "did not converge" in str(raised.value)


def test_contrast_limits_and_the_default_sweep():
    lines = demhom.solve("thermal", "rayleigh", [0, math.inf], demhom.square_array(0.5))
    assert [l["contrast"] for l in lines] == [0.0, math.inf]
    # Keller's reciprocity of the square array: lambda(0) lambda(inf) = 1.
    assert lines[0]["value"] * lines[1]["value"] == pytest.approx(1.0, abs=1e-10)
    assert len(demhom.solve("thermal", "hashin")) == 13


def test_a_solve_releases_the_gil_and_stops_between_cases_on_interrupt(sigint_raises):
    # 48 distinct contrasts, none solved before (solved cases are cached), and the time
    # of one warm solve: a first solve pays the start-up that the later ones do not.
    contrasts = [0.011 * 1.2**k for k in range(48)]
    demhom.solve("thermal", "fft", 0.3, resolution=512)
    one = time.perf_counter()
    demhom.solve("thermal", "fft", 0.7, resolution=512)
    one = time.perf_counter() - one
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    timer = threading.Timer(max(3 * one, 0.2), lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            demhom.solve("thermal", "fft", contrasts, resolution=512)
    finally:
        stop.set()
        counter.join()
        timer.cancel()
    elapsed = time.perf_counter() - started
    # Python ran beside the solve (the GIL was released) ...
    assert len([t for t in ticks if t > started]) > 10
    # ... and the interrupt stopped it well before its 48 cases were done.
    assert elapsed < 0.5 * len(contrasts) * one


def test_a_suite_runs_into_a_folder_and_reads_back(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(
        "\n".join(
            [
                'name = "tiny"',
                'description = "two arrays, the multipole reference and Hashin"',
                "contrasts = [0.1, 10]",
                'problems = ["thermal"]',
                'reference = "rayleigh"',
                "[[microstructures]]",
                'id = "square-0.3"',
                'cell = { microstructure = "square-array", fraction = 0.3 }',
                "[[microstructures]]",
                'id = "hex-0.5"',
                'cell = { microstructure = "hexagonal", fraction = 0.5 }',
                "[[methods]]",
                'id = "rayleigh"',
                "[[methods]]",
                'id = "hashin"',
            ]
        )
    )
    summary = demhom.run_suite(str(suite), tmp_path / "out")
    assert summary["failed"] == []
    assert summary["computed"] == 8
    again = demhom.run_suite(str(suite), tmp_path / "out")
    assert again["computed"] == 0 and again["reused"] == 8
    rows = demhom.read_results(tmp_path / "out")
    assert {r["instance"] for r in rows} == {"square-0.3", "hex-0.5"}
    for row in rows:
        cell = demhom.square_array(0.3) if row["instance"] == "square-0.3" else demhom.hexagonal_array(0.5)
        (line,) = demhom.solve("thermal", row["method"], row["contrast"], cell)
        assert row["value"] == line["value"]


def test_methods_and_suites_are_listed():
    ids = {m["id"] for m in demhom.methods()}
    assert {"dem", "fft", "fem", "fem-periodic", "rayleigh", "hashin", "mori-tanaka"} <= ids
    assert {"paper", "arrays", "random"} <= set(demhom.suites())


def test_fft_fields_have_the_documented_shapes_and_the_applied_means():
    hexagonal = demhom.hexagonal_array(0.5)
    (line,) = demhom.solve("thermal", "fft", 10, hexagonal, resolution=64)
    gradient, flux = demhom.fields("thermal", "fft", 10, hexagonal, resolution=64)
    assert gradient["name"] == "temperature_gradient" and flux["name"] == "heat_flux"
    ny, nx = gradient["ny"], gradient["nx"]
    assert nx == 64 and gradient["data"].shape == (ny, nx, 2) and gradient["data"].dtype == np.float64
    # The mean gradient is the applied macroscopic gradient (the fluctuation is periodic).
    mean = gradient["data"].reshape(-1, 2).mean(axis=0)
    assert np.allclose(mean, gradient["load"], rtol=0, atol=1e-10)
    # The mean flux is -Lambda G: its y component is the answer's lambda_yy (normalized).
    conductivity = 30.0  # the matrix conductivity, W/(m K)
    mean_flux = flux["data"].reshape(-1, 2).mean(axis=0)
    assert -mean_flux[1] / conductivity == pytest.approx(line["tensor"][1][1], rel=1e-6)
    # The arrays own the library's buffers (no copy on the way to numpy).
    assert not gradient["data"].flags["OWNDATA"] and not isinstance(gradient["data"].base, np.ndarray)
    strain, _stress = demhom.fields("shear", "fft", 10, hexagonal, resolution=64)
    assert strain["data"].shape == (ny, nx, 3)
    assert np.allclose(strain["data"].reshape(-1, 3).mean(axis=0), strain["load"], rtol=0, atol=1e-10)


def test_box_fields_are_voxel_arrays_with_the_applied_means():
    # A 3D array of phases in, numpy fields of shape (nz, ny, nx, components) out.
    n = 12
    centres = (np.arange(n) + 0.5) / n - 0.5
    z, y, x = np.meshgrid(centres, centres, centres, indexing="ij")
    inside = (x**2 + (y / 0.8) ** 2 + (z / 1.2) ** 2) < 0.35**2
    gradient, flux = demhom.fields("thermal", "fft", 10, inside, voxel_size=1.0 / n, resolution=n)
    assert gradient["data"].shape == (n, n, n, 3) and (gradient["nz"], gradient["lz"]) == (n, pytest.approx(1.0))
    assert gradient["components"] == ["dT/dx", "dT/dy", "dT/dz"]
    mean = gradient["data"].reshape(-1, 3).mean(axis=0)
    assert np.allclose(mean, [0.0, 1.0, 0.0], rtol=0, atol=1e-9)
    # Heat flows down the gradient: the mean flux along y is -lambda_yy, above the matrix's
    # conductivity (30 W/(m K)) with conducting inclusions.
    assert -flux["data"][..., 1].mean() > 30.0
    # The same voxels as the index order says: the inclusion (y squeezed) is where the
    # flux is strongest, at the centre of the box.
    centre = flux["data"][n // 2, n // 2, n // 2, 1]
    corner = flux["data"][0, 0, 0, 1]
    assert -centre > -corner
    strain, stress = demhom.fields("shear", "fft", 10, inside, voxel_size=1.0 / n, resolution=n)
    assert strain["data"].shape == (n, n, n, 6) and stress["components"][5] == "sxy"
    assert np.allclose(strain["data"].reshape(-1, 6).mean(axis=0), [0, 0, 0, 0, 0, 1], rtol=0, atol=1e-9)


def test_dem_fields_are_particle_arrays_within_the_imposed_values():
    (temperature,) = [f for f in demhom.fields("thermal", "dem", 10, particles=300) if f["name"] == "temperature"]
    n = temperature["centres"].shape[0]
    assert temperature["data"].shape == (n, 1) and temperature["radii"].shape == (n,)
    low, high = min(temperature["load"]), max(temperature["load"])
    # A steady conduction solution obeys the maximum principle.
    assert low - 1e-9 <= temperature["data"].min() and temperature["data"].max() <= high + 1e-9
    (displacement,) = [f for f in demhom.fields("tension", "dem", 10, particles=300) if f["name"] == "displacement"]
    assert displacement["data"].shape == (displacement["centres"].shape[0], 3)
    with pytest.raises(ValueError, match="gives no fields"):
        demhom.fields("thermal", "hashin", 10)


def test_a_suite_stops_between_instances_on_interrupt(tmp_path, sigint_raises):
    lines = ['name = "six"', 'description = "six square arrays"', "contrasts = [10]", 'problems = ["thermal"]', 'reference = "fft"']
    for f in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6):
        lines += ["[[microstructures]]", f'id = "square-{f}"', f'cell = {{ microstructure = "square-array", fraction = {f} }}']
    lines += ["[[methods]]", 'id = "fft"', "settings = { fft = { resolution = 512 } }"]
    suite = tmp_path / "six.toml"
    suite.write_text("\n".join(lines))
    # The time of one warm solve of a cell the suite does not hold (solved cases are
    # cached, and a first solve pays the start-up that the later ones do not).
    demhom.solve("thermal", "fft", 10, demhom.square_array(0.35), resolution=512)
    one = time.perf_counter()
    demhom.solve("thermal", "fft", 10, demhom.square_array(0.25), resolution=512)
    one = time.perf_counter() - one
    timer = threading.Timer(2.5 * one, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            demhom.run_suite(str(suite), tmp_path / "out")
    finally:
        timer.cancel()
    # The instances finished before the interrupt are stored and reused.
    summary = demhom.run_suite(str(suite), tmp_path / "out")
    assert summary["failed"] == []
    assert 1 <= summary["reused"] < 6 and summary["reused"] + summary["computed"] == 6


def test_box_helpers_pose_the_boxes_of_the_command_line(cli):
    # Aligned short fibres conduct best along them (z), and every direction lies within
    # the Wiener bounds; the sphere array is isotropic to the solver tolerance.
    box = demhom.short_fibres(0.1, fibres=8, aspect=3, orientation="aligned")
    assert (box.kind, box.fraction) == ("short-fibres", pytest.approx(0.1, abs=1e-12))
    (line,) = demhom.solve("thermal", "fft", 10, box, resolution=32, fft={"box": {"refine_check": False}})
    tensor = np.array(line["tensor"])
    # The tensor is in W/(m K), the value lambda_yy / lambda_m.
    diagonal = np.diag(tensor) * line["value"] / tensor[1, 1]
    assert 1 / (0.9 + 0.1 / 10) < diagonal.min() and diagonal.max() < 0.9 + 0.1 * 10
    assert diagonal[2] > 1.05 * max(diagonal[0], diagonal[1])
    (line,) = demhom.solve("thermal", "fft", 10, demhom.sphere_array("bcc", 0.3), resolution=24, fft={"box": {"refine_check": False}})
    diagonal = np.diag(np.array(line["tensor"]))
    assert np.allclose(diagonal, diagonal[0], rtol=1e-6)
    assert demhom.random_spheres(0.2, spheres=10).kind == "spheres"
    with pytest.raises(ValueError, match="aspect"):
        demhom.short_fibres(0.1, aspect=0.5)


def test_a_voxel_array_is_the_box_of_its_voxels():
    # The centre voxels of the simple cubic array at 16^3, given as a numpy array of
    # phases, are the box the FFT solves for `sc` on centre voxels: the same tensor.
    n, f = 16, 0.3
    radius = (3 * f / (4 * math.pi)) ** (1 / 3)
    centres = (np.arange(n) + 0.5) / n - 0.5
    z, y, x = np.meshgrid(centres, centres, centres, indexing="ij")
    inside = x**2 + y**2 + z**2 < radius**2
    box = demhom.volume(inside, 1.0 / n)
    assert box.dim == 3 and box.lz == pytest.approx(1.0) and box.thickness is None
    assert box.fraction == pytest.approx(inside.mean(), abs=1e-15)
    settings = dict(resolution=n, pixels="centre", fft={"box": {"refine_check": False}})
    voxels = demhom.solve("thermal", "fft", 10, inside, voxel_size=1.0 / n, **settings)[0]
    array = demhom.solve("thermal", "fft", 10, "sc", fraction=f, side=1.0, **settings)[0]
    assert voxels["dim"] == 3
    assert np.allclose(voxels["tensor"], array["tensor"], rtol=0, atol=1e-12)
    with pytest.raises(ValueError):
        demhom.solve("thermal", "fft", 10, inside)
