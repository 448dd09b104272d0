"""Type stubs of the compiled module ``demhom._demhom`` (wrapped by ``demhom``)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class NotConvergedError(RuntimeError):
    """An iterative solver reached its iteration limit before its tolerance."""

class NumericalError(RuntimeError):
    """A numerical failure: a singular system, a non-finite value, an internal error."""

class Microstructure:
    """A periodic cell (m): a plane cell (periods, thickness, inclusions) or a 3D box."""

    @property
    def dim(self) -> int: ...
    @property
    def lx(self) -> float: ...
    @property
    def ly(self) -> float: ...
    @property
    def lz(self) -> Optional[float]: ...
    @property
    def thickness(self) -> Optional[float]: ...
    @property
    def fraction(self) -> float: ...
    @property
    def kind(self) -> str: ...
    def circles(self) -> Optional[Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
        """(centres (n, 2), radii (n,)) in m, or None for an image."""
    def image(self) -> Optional[npt.NDArray[np.uint8]]:
        """The phase image (ny, nx), top row first, or None for circles."""
    def pixelate(self, nx: int, ny: Optional[int] = None) -> npt.NDArray[np.uint8]:
        """Phases (ny, nx) sampled at the pixel centres, top row first; ny defaults to
        the FFT grid of resolution nx (the 7-smooth integer nearest nx ly / lx)."""
    def to_json(self) -> str: ...

def microstructure_from_spec(spec_json: str) -> Microstructure: ...
def microstructure_from_circles(
    lx: float,
    ly: float,
    centres: npt.NDArray[np.float64],
    radii: npt.NDArray[np.float64],
    thickness: float,
) -> Microstructure: ...
def microstructure_from_image(
    labels: npt.NDArray[np.uint8], lx: float, ly: float, thickness: float
) -> Microstructure: ...
def microstructure_from_volume(labels: npt.NDArray[np.uint8], voxel_size: float) -> Microstructure: ...
def solve(
    problem: str,
    method: str,
    contrasts: Sequence[float],
    microstructure: Optional[Microstructure] = None,
    config_file: Optional[Union[str, PathLike]] = None,
    overrides: Optional[str] = None,
    options: Sequence[str] = ...,
) -> List[str]:
    """The command line's JSON result lines."""
def fields(
    problem: str,
    method: str,
    contrast: float,
    microstructure: Optional[Microstructure] = None,
    config_file: Optional[Union[str, PathLike]] = None,
    overrides: Optional[str] = None,
    options: Sequence[str] = ...,
) -> List[Dict[str, Any]]:
    """The solution fields of one solve (see ``demhom.fields``)."""
def methods() -> List[Tuple[str, str, str, List[str]]]: ...
def suites() -> List[Tuple[str, str]]: ...
def run_suite(
    suite: str,
    out: Union[str, PathLike],
    quick: bool = False,
    force: bool = False,
    references: Optional[Union[str, PathLike]] = None,
    config_file: Optional[Union[str, PathLike]] = None,
    overrides: Optional[str] = None,
) -> str: ...
def clear_cache() -> None:
    """Forgets the packings, calibrations and solves kept between calls."""
