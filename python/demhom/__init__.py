"""demhom from Python: effective thermoelastic properties of 2D fibre composites.

Every method of the command line (DEM, FFT, FE, the multipole references and the
analytical models) answers the same question: a cell, a problem and a contrast in,
normalized effective properties out.

Conventions (the command line's):

* Lengths are in m. The paper's cell is a square of side 0.035 m with one centred fibre.
* ``contrast`` c is the fibre-to-matrix ratio of the conductivity (``"thermal"``) or the
  Young modulus (``"tension"``, ``"shear"``); 0 is a pore, ``math.inf`` a perfectly
  conducting or rigid fibre.
* ``value`` is normalized by the matrix: lambda*/lambda_m, E*/E_m, nu* (not normalized)
  and G*/G_m; ``tensor`` is the normalized 2x2 conductivity or 3x3 Voigt stiffness
  (plane stress) when the method gives it.

Settings take the command line's names with underscores (``particles=2000``,
``boundary="periodic"``, ``resolution=256``) or whole configuration sections as dicts
(``packing={"particles": 2000}``, ``fft={"scheme": "cg"}``); ``config="file.toml"``
reads a configuration file first. ``demhom config --print-default`` lists every key.
"""

from __future__ import annotations

import csv
import json
import math
import os
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

import numpy as np

from . import _demhom
from ._demhom import Microstructure, NotConvergedError, NumericalError, clear_cache

__version__ = _demhom.__version__

__all__ = [
    "Microstructure",
    "NotConvergedError",
    "NumericalError",
    "PROBLEMS",
    "circles",
    "clear_cache",
    "fields",
    "hexagonal_array",
    "image",
    "methods",
    "paper_cell",
    "random_cell",
    "random_spheres",
    "read_results",
    "run_suite",
    "short_fibres",
    "solve",
    "sphere_array",
    "square_array",
    "suites",
    "volume",
]

PROBLEMS = ("thermal", "tension", "shear")
"""The problems: conduction, the tensile test (E*, nu*) and the shear test (G*)."""

# The configuration's sections: a setting with one of these names is a section (a dict).
_SECTIONS = (
    "cell",
    "matrix",
    "inclusion",
    "sweep",
    "homogeneous_test",
    "packing",
    "dem_thermal",
    "dem_elastic",
    "fft",
    "fem",
    "quick",
)

_PAPER_SIDE = 0.035


def _cell(**spec: Any) -> Microstructure:
    spec = {k: v for k, v in spec.items() if v is not None}
    return _demhom.microstructure_from_spec(json.dumps(spec))


def paper_cell(
    side: float = _PAPER_SIDE,
    fibre_radius: Optional[float] = None,
    fraction: Optional[float] = None,
    thickness: float = 1.0,
) -> Microstructure:
    """The paper's cell: a square of side ``side`` (m) with one centred fibre of radius
    ``fibre_radius`` (m; default 0.25 side) or area ``fraction``."""
    if fibre_radius is None and fraction is None:
        fibre_radius = 0.25 * side
    return _cell(
        microstructure="single",
        side=side,
        fibre_radius=fibre_radius,
        fraction=fraction,
        thickness=thickness,
    )


def square_array(fraction: float, side: float = _PAPER_SIDE, thickness: float = 1.0) -> Microstructure:
    """The square array of period ``side`` (m) at fibre area ``fraction`` (< pi/4)."""
    return _cell(microstructure="square-array", side=side, fraction=fraction, thickness=thickness)


def hexagonal_array(
    fraction: float, spacing: float = _PAPER_SIDE, thickness: float = 1.0
) -> Microstructure:
    """The hexagonal array of fibre spacing ``spacing`` (m) in its rectangular period
    spacing x sqrt(3) spacing (two fibres), at fibre area ``fraction`` (< 0.9069)."""
    return _cell(microstructure="hexagonal", side=spacing, fraction=fraction, thickness=thickness)


def random_cell(
    fraction: float,
    fibres: int = 30,
    min_gap: float = 0.0,
    seed: int = 1,
    side: float = _PAPER_SIDE,
    thickness: float = 1.0,
) -> Microstructure:
    """A square periodic cell of side ``side`` (m) with ``fibres`` equal fibres at area
    ``fraction``, placed at random (seed ``seed``) at least ``min_gap`` fibre radii apart."""
    return _cell(
        microstructure="random",
        side=side,
        fraction=fraction,
        fibres=fibres,
        min_gap=min_gap,
        geometry_seed=seed,
        thickness=thickness,
    )


def sphere_array(lattice: str, fraction: float, side: float = _PAPER_SIDE) -> Microstructure:
    """One cubic cell of side ``side`` (m) of the ``"sc"``, ``"bcc"`` or ``"fcc"`` array of
    spheres at volume ``fraction`` (below touching)."""
    return _cell(microstructure=lattice, side=side, fraction=fraction)


def random_spheres(
    fraction: float, spheres: int = 30, min_gap: float = 0.0, seed: int = 1, side: float = _PAPER_SIDE
) -> Microstructure:
    """A periodic cube of side ``side`` (m) with ``spheres`` equal spheres at volume
    ``fraction``, grown at random (seed ``seed``) at least ``min_gap`` radii apart."""
    return _cell(
        microstructure="spheres", side=side, fraction=fraction, spheres=spheres, min_gap=min_gap, geometry_seed=seed
    )


def short_fibres(
    fraction: float,
    fibres: int = 30,
    aspect: float = 5.0,
    orientation: str = "random",
    min_gap: float = 0.0,
    seed: int = 1,
    side: float = _PAPER_SIDE,
) -> Microstructure:
    """A periodic cube of side ``side`` (m) with ``fibres`` equal spherocylinders of
    ``aspect`` (tip-to-tip length over diameter) at volume ``fraction``, placed by random
    sequential addition (seed ``seed``) at least ``min_gap`` radii apart, their axes
    ``"aligned"`` (along z), ``"planar"`` (uniform in the x-y plane) or ``"random"``."""
    return _cell(
        microstructure="short-fibres",
        side=side,
        fraction=fraction,
        fibres=fibres,
        aspect=aspect,
        orientation=orientation,
        min_gap=min_gap,
        geometry_seed=seed,
    )


def circles(
    centres: Any, radii: Any, lx: float, ly: Optional[float] = None, thickness: float = 1.0
) -> Microstructure:
    """A periodic cell ``lx`` x ``ly`` (m; ``ly`` defaults to ``lx``) with circular fibres:
    ``centres`` of shape (n, 2) and ``radii`` of shape (n,) or a scalar, in m. Fibres
    may cross the cell boundary (periodic wrap) but must not overlap."""
    centres = np.ascontiguousarray(centres, dtype=np.float64)
    if centres.ndim == 1 and centres.size == 2:
        centres = centres.reshape(1, 2)
    radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), (centres.shape[0],))
    return _demhom.microstructure_from_circles(
        float(lx), float(lx if ly is None else ly), centres, np.ascontiguousarray(radii), thickness
    )


def image(
    phases: Any,
    lx: Optional[float] = None,
    ly: Optional[float] = None,
    *,
    pixel_size: Optional[float] = None,
    threshold: float = 0.5,
    thickness: float = 1.0,
) -> Microstructure:
    """A periodic cell from a segmented image: ``phases`` of shape (ny, nx), the top row
    first (as ``matplotlib.pyplot.imshow`` shows it). Booleans and integers: non-zero is
    fibre; floats (grey levels in [0, 1]): fibre where >= ``threshold``. The cell is
    ``lx`` x ``ly`` (m; ``ly`` defaults to square pixels, lx ny / nx), or give the side
    ``pixel_size`` (m) of square pixels instead."""
    labels = _labels(phases, threshold, 2, "a phase image is 2D (ny, nx)")
    ny, nx = labels.shape
    if (pixel_size is None) == (lx is None):
        raise ValueError("invalid input: give the cell width lx or the pixel_size (m), not both")
    if pixel_size is not None:
        if ly is not None:
            raise ValueError("invalid input: pixel_size sets ly; do not give both")
        lx, ly = nx * pixel_size, ny * pixel_size
    elif ly is None:
        ly = lx * ny / nx
    return _demhom.microstructure_from_image(labels, float(lx), float(ly), thickness)


def volume(phases: Any, voxel_size: float, *, threshold: float = 0.5) -> Microstructure:
    """A periodic box from a segmented voxel image: ``phases`` of shape (nz, ny, nx),
    ``phases[k, j, i]`` the voxel (i, j, k) at ((i + 1/2) h, (j + 1/2) h, (k + 1/2) h)
    with h = ``voxel_size`` (m). Booleans and integers: non-zero is inclusion; floats
    (grey levels in [0, 1]): inclusion where >= ``threshold``."""
    labels = _labels(phases, threshold, 3, "a voxel image is 3D (nz, ny, nx)")
    return _demhom.microstructure_from_volume(labels, float(voxel_size))


def _labels(phases: Any, threshold: float, rank: int, shape_rule: str) -> Any:
    """0/1 bytes of an image of phases: booleans and integers non-zero, floats at or
    above ``threshold``; an array not of rank ``rank`` is refused with ``shape_rule``."""
    phases = np.asarray(phases)
    if phases.ndim != rank:
        raise ValueError(f"invalid input: {shape_rule}, got shape {phases.shape}")
    if np.issubdtype(phases.dtype, np.floating):
        labels = phases >= threshold
    else:
        labels = phases != 0
    return np.ascontiguousarray(labels, dtype=np.uint8)


def _microstructure(microstructure: Any, settings: Dict[str, Any]):
    """The cell argument of :func:`solve` and :func:`fields`: a file or name goes into
    the settings; a numpy array of phases becomes an image (2D, with ``pixel_size``)
    or a voxel box (3D, with ``voxel_size``), with ``threshold`` for grey levels."""
    if isinstance(microstructure, (str, os.PathLike)):
        settings["microstructure"] = os.fspath(microstructure)
        return None
    if isinstance(microstructure, (np.ndarray, list)):
        phases = np.asarray(microstructure)
        threshold = settings.pop("threshold", 0.5)
        if phases.ndim == 3:
            if "voxel_size" not in settings:
                raise ValueError("invalid input: a 3D array of phases needs voxel_size (m)")
            return volume(phases, settings.pop("voxel_size"), threshold=threshold)
        if "pixel_size" not in settings:
            raise ValueError("invalid input: a 2D array of phases needs pixel_size (m)")
        return image(phases, pixel_size=settings.pop("pixel_size"), threshold=threshold)
    return microstructure


def _option_words(settings: Dict[str, Any]) -> List[str]:
    """Command-line words of the settings: ``particles=2000`` -> ``--particles=2000``;
    True -> the bare flag; False and None -> nothing; a sequence -> comma-separated."""
    words: List[str] = []
    for key, value in settings.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            words.append(flag)
        elif isinstance(value, (list, tuple, range, np.ndarray)):
            words.append(flag + "=" + ",".join(_word(v) for v in value))
        else:
            words.append(flag + "=" + _word(value))
    return words


def _word(value: Any) -> str:
    if isinstance(value, float):
        return "inf" if value == math.inf else repr(value)
    return str(value)


def _split(config: Any, settings: Dict[str, Any]):
    sections = {k: settings.pop(k) for k in list(settings) if k in _SECTIONS}
    for name, section in sections.items():
        if not isinstance(section, dict):
            raise ValueError(
                f"invalid input: setting '{name}' is a configuration section: give a dict"
            )
    config_file = None if config is None else os.fspath(config)
    overrides = json.dumps(sections, allow_nan=False) if sections else None
    return config_file, overrides, _option_words(settings)


def _contrasts(contrast: Union[None, float, Iterable[float]]) -> List[float]:
    if contrast is None:
        return []
    if isinstance(contrast, (int, float, np.floating, np.integer)):
        return [float(contrast)]
    return [float(c) for c in contrast]


def _line(text: str) -> Dict[str, Any]:
    line = json.loads(text)
    if line.get("contrast") == "inf":
        line["contrast"] = math.inf
    return line


def solve(
    problem: str,
    method: str,
    contrast: Union[None, float, Sequence[float]] = None,
    microstructure: Union[None, Microstructure, str, os.PathLike] = None,
    *,
    config: Union[None, str, os.PathLike] = None,
    **settings: Any,
) -> List[Dict[str, Any]]:
    """Solves ``problem`` (``"thermal"``, ``"tension"`` or ``"shear"``) with ``method``
    (``methods()`` lists them) at ``contrast`` (a number or a sequence; None: the paper's
    13 contrasts) on ``microstructure``: a :class:`Microstructure`, a numpy array of
    phases (2D (ny, nx) with ``pixel_size``, or 3D (nz, ny, nx) with ``voxel_size``, m),
    or the command line's ``--microstructure`` (``"square-array"``, ``"hexagonal"``,
    ``"random"``, ``"sc"``, ``"spheres"``, ``"short-fibres"`` or a file) completed by settings such as
    ``fraction=0.5``; None: the paper's cell. A box (3D) answers with the 3x3 or 6x6
    ``tensor`` and ``dim`` 3.

    Returns one dict per result line, with the keys of ``demhom thermal|elastic --format
    json``: ``method``, ``row``, ``problem``, ``property``, ``contrast`` (a float,
    ``math.inf`` for a perfect conductor or rigid fibre), ``value``, ``seconds``, the
    method's diagnostics and, when given, ``tensor``; with ``seeds=[1, 2, 3, 4]`` the
    mean over the packing seeds with ``std``, ``ci95`` and ``seeds``.
    ``pandas.DataFrame(solve(...))`` is a table.

    Raises ``ValueError`` for invalid input (the command line's message),
    ``NotConvergedError`` when a solver does not converge and ``NumericalError`` for a
    numerical failure (both ``RuntimeError``). The solve releases the GIL; Ctrl-C stops
    it between cases.
    """
    microstructure = _microstructure(microstructure, settings)
    config_file, overrides, words = _split(config, settings)
    lines = _demhom.solve(
        problem,
        method,
        _contrasts(contrast),
        microstructure,
        config_file,
        overrides,
        words,
    )
    return [_line(t) for t in lines]


def fields(
    problem: str,
    method: str,
    contrast: float,
    microstructure: Union[None, Microstructure, str, os.PathLike] = None,
    *,
    config: Union[None, str, os.PathLike] = None,
    **settings: Any,
) -> List[Dict[str, Any]]:
    """The solution fields of one solve (same arguments as :func:`solve`, one contrast):
    the FFT's pixel fields (``temperature_gradient`` K/m and ``heat_flux`` W/m^2, or
    ``strain`` and ``stress`` Pa, Voigt order xx, yy, xy, or xx, yy, zz, yz, xz, xy on a
    box, with the engineering shear strain) and the DEM's particle fields
    (``temperature`` K, or ``displacement`` m with the rotation rad).

    Each field is a dict: ``name``, ``components`` (names in storage order), ``units``,
    ``data`` (numpy, float64: shape (ny, nx, components) on the pixel grid, row 0 at
    y = 0, i.e. bottom-up unlike an image; shape (nz, ny, nx, components) on the voxels of
    a box; shape (particles, components) on particles), ``load`` and ``load_meaning``
    (the macroscopic gradient or strain the field answers, or the imposed boundary values
    of a test between walls), and ``lx``, ``ly``, ``nx``, ``ny`` (grid; with ``lz``,
    ``nz`` on a box) or ``centres`` (particles, 2) and ``radii`` (particles,) in m. The
    arrays own the library's buffers: nothing is copied. Methods without fields (the
    FE and the analytical models) raise ``ValueError``.
    """
    microstructure = _microstructure(microstructure, settings)
    config_file, overrides, words = _split(config, settings)
    return _demhom.fields(problem, method, float(contrast), microstructure, config_file, overrides, words)


def methods() -> List[Dict[str, Any]]:
    """The registered methods: ``id``, ``row`` (table label), ``description`` and the
    ``problems`` they answer."""
    return [
        {"id": i, "row": r, "description": d, "problems": p}
        for (i, r, d, p) in _demhom.methods()
    ]


def suites() -> Dict[str, str]:
    """The bundled benchmark suites: name -> description."""
    return dict(_demhom.suites())


def run_suite(
    suite: str,
    out: Union[str, os.PathLike],
    *,
    quick: bool = False,
    force: bool = False,
    references: Union[None, str, os.PathLike] = None,
    config: Union[None, str, os.PathLike] = None,
    **sections: Any,
) -> Dict[str, Any]:
    """Runs a benchmark suite (a bundled name, ``suites()``, or a TOML file; ``"paper"``
    is the paper's reproduction, checked against ``references``) into the folder
    ``out``, as ``demhom reproduce --suite SUITE --out OUT`` does: cases already stored
    there are reused. Returns the run's summary (cases computed, reused, failed, and the
    band check). ``read_results(out)`` reads the values back. The run releases the GIL;
    Ctrl-C stops it before its next instance (microstructure) and raises
    ``KeyboardInterrupt``: the finished cases stay stored and a rerun resumes."""
    config_file, overrides, words = _split(config, sections)
    if words:
        raise ValueError(
            f"invalid input: a suite takes configuration sections only, not {' '.join(words)}"
        )
    summary = _demhom.run_suite(
        suite,
        os.fspath(out),
        quick,
        force,
        None if references is None else os.fspath(references),
        config_file,
        overrides,
    )
    return json.loads(summary)


def _number(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def read_results(folder: Union[str, os.PathLike]) -> List[Dict[str, Any]]:
    """The values of a run or suite folder: the rows of ``results.csv`` (a run) or of
    every instance's ``results.csv`` (a suite, with an ``instance`` key), numbers as
    floats."""
    folder = os.fspath(folder)
    found = []
    if os.path.isfile(os.path.join(folder, "results.csv")):
        found.append((None, os.path.join(folder, "results.csv")))
    else:
        for name in sorted(os.listdir(folder)):
            path = os.path.join(folder, name, "results.csv")
            if os.path.isfile(path):
                found.append((name, path))
    if not found:
        raise ValueError(f"invalid input: {folder}: no results.csv (not a demhom run folder)")
    rows: List[Dict[str, Any]] = []
    for instance, path in found:
        with open(path, newline="") as handle:
            for row in csv.DictReader(handle):
                record = {k: _number(v) for k, v in row.items()}
                if instance is not None:
                    record["instance"] = instance
                rows.append(record)
    return rows
