# The native module sgp._sgp (client/python/src, PyO3 + rust-numpy): its
# names and signatures. tests/test_native_stub.py fails when this file and
# the built module differ (names, parameters, their kinds and defaults).
from os import PathLike
from typing import Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
U32 = npt.NDArray[np.uint32]

STATUS_NAMES: tuple[str, ...]
LIMIT_BITS: tuple[tuple[str, int], ...]
REACH_NAMES: tuple[str, ...]
WINDOW: int
SIMD: str
HASH_SCHEME: str
PRESETS: tuple[str, ...]
VERSION: str

class Platform:
    @staticmethod
    def preset(name: str) -> Platform: ...
    @staticmethod
    def from_toml(path: Union[str, PathLike[str]]) -> Platform: ...
    @staticmethod
    def parse(text: str, origin: str = "<string>") -> Platform: ...
    @staticmethod
    def load(arg: str) -> Platform: ...
    @property
    def name(self) -> str: ...
    @property
    def hash(self) -> str: ...
    @property
    def stroke(self) -> Optional[tuple[float, float]]: ...
    @property
    def home(self) -> Optional[list[float]]: ...
    @property
    def payload_mass(self) -> float: ...
    @property
    def limits(self) -> Optional[dict[str, object]]: ...
    @property
    def spec(self) -> dict[str, object]: ...

def inverse(
    model: Platform, x: F64, xd: F64, xdd: F64, *, t: Optional[F64] = None,
    out: Optional[tuple[F64, F64, U32]] = None, warnings: Optional[U32] = None,
    limbs: Optional[tuple[F64, F64, F64]] = None, threads: int = 1,
) -> tuple[F64, F64, U32]: ...
def check_limits(
    model: Platform, x: F64, xd: F64, xdd: F64, *, t: Optional[F64] = None,
    out: Optional[tuple[U32, U32]] = None, threads: int = 1,
) -> tuple[U32, U32]: ...
def forward(
    model: Platform, x: F64, xd: F64, tau: F64, *, out: Optional[tuple[F64, F64, U32]] = None, threads: int = 1,
) -> tuple[F64, F64, U32]: ...
def fk(
    model: Platform, d: F64, d_dot: Optional[F64] = None, d_ddot: Optional[F64] = None, *, cold: bool = False,
    guess: Optional[Sequence[float]] = None, out: Optional[tuple[F64, F64, F64, U32, U32]] = None, threads: int = 1,
) -> tuple[F64, F64, F64, U32, U32]: ...
def classify(
    model: Platform, x: F64, *, max_condition: float = 1000.0, out: Optional[tuple[U32, F64]] = None,
    threads: int = 1,
) -> tuple[U32, F64]: ...
def axis(lo: float, hi: float, n: int) -> F64: ...
def simulate(
    model: Platform, *, case: Optional[int] = None, reference: Optional[tuple[F64, F64, F64, F64]] = None,
    tau: Optional[tuple[F64, F64]] = None, kp: Optional[float] = None, kd: Optional[float] = None,
    payload: Optional[float] = None, tau_limit: Optional[float] = None, dt: float = 0.001,
    steps: Optional[int] = None, out: Optional[tuple[F64, F64, F64, F64, F64]] = None,
) -> tuple[F64, F64, F64, F64, F64, int, int]: ...
def retime(
    model: Platform, *, case: Optional[int] = None, path: Optional[tuple[F64, F64, F64, F64]] = None,
    waypoints: Optional[tuple[F64, F64]] = None, force_max: Optional[float] = None,
    speed_max: Optional[float] = None, payload: Optional[float] = None, grid: int = 1000, dt: float = 0.001,
) -> tuple[F64, F64, F64, F64, F64, F64, list[str], dict[str, object]]: ...
