import os
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

__version__: str

class InputError(ValueError):
    """A bad input; the message names the field and its allowed range."""

class SimulationResult:
    summary: Dict[str, Any]
    def __init__(self, summary: Dict[str, Any], columns: List[Tuple[str, List[float]]]) -> None: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def timeseries(self) -> Any:
        """pandas.DataFrame if pandas is installed, else Dict[str, numpy.ndarray]."""

_Path = Union[str, os.PathLike[str]]
_Progress = Union[bool, Callable[[int, int], None], None]

class Simulator:
    def set(
        self,
        *,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        amplitudes_deg: Optional[List[float]] = None,
        biases_deg: Optional[List[float]] = None,
        joint_targets_deg: Optional[List[float]] = None,
        free_length_m: Optional[float] = None,
    ) -> None: ...
    def advance(self, dt: float) -> None: ...
    def reset(self) -> None: ...
    def state(self) -> Dict[str, Any]: ...
    @property
    def time_s(self) -> float: ...
    @property
    def period_s(self) -> float: ...
    @property
    def joints(self) -> List[str]: ...
    @property
    def mass_kg(self) -> float: ...
    @property
    def body_length_m(self) -> float: ...
    @property
    def free_length_range_m(self) -> Optional[Tuple[float, float]]: ...

class Study:
    @classmethod
    def load(cls, path: _Path) -> Study: ...
    @property
    def path(self) -> str: ...
    @property
    def n_cases(self) -> int: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def parameters(self) -> List[str]: ...

def sweep(
    study: Union[_Path, Study],
    out: Optional[_Path] = None,
    *,
    executor: str = "local",
    shard: Tuple[int, int] = (0, 1),
    fresh: bool = False,
    chunk_size: Optional[int] = None,
    progress: _Progress = True,
) -> Any:
    """pandas.DataFrame (the columns of results.csv), or Dict[str, numpy.ndarray]."""

class OptimizeResult:
    summary: Dict[str, Any]
    @property
    def best(self) -> Dict[str, float]: ...
    @property
    def pareto(self) -> Any: ...
    @property
    def per(self) -> Any: ...

class IdentifyResult:
    summary: Dict[str, Any]
    @property
    def best(self) -> Dict[str, float]: ...
    @property
    def cases(self) -> Any: ...
    @property
    def surface(self) -> Any: ...
    @property
    def evaluations(self) -> Any: ...
    @property
    def fits(self) -> List[Any]: ...

class AnalysisResult:
    summary: Dict[str, Any]
    @property
    def runs(self) -> Any: ...

def optimize(study: _Path, out: Optional[_Path] = None) -> OptimizeResult: ...
def identify(path: _Path, method: str = "grid", out: Optional[_Path] = None) -> IdentifyResult: ...
def analyze(
    path: _Path,
    *,
    mass_kg: Optional[float] = None,
    body_length_m: Optional[float] = None,
    frequency_hz: Optional[float] = None,
    lever_ratio: Optional[float] = None,
    body: Optional[str] = None,
    fin_marker: Optional[str] = None,
    max_gap_s: Optional[float] = None,
) -> AnalysisResult: ...

class Robot:
    @classmethod
    def load(cls, path: _Path) -> Robot: ...
    @classmethod
    def bundled(cls, name: str) -> Robot: ...
    def simulator(
        self,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        *,
        current_m_s: Optional[float] = None,
        servo_model: bool = False,
        gait: Optional[str] = None,
        mode: Optional[str] = None,
        gamma_m: Optional[float] = None,
        delta_l_m: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
    ) -> Simulator: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    def simulate(
        self,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        duration_s: Optional[float] = None,
        *,
        current_m_s: Optional[float] = None,
        thrust_test: bool = False,
        servo_model: bool = False,
        gait: Optional[str] = None,
        mode: Optional[str] = None,
        gamma_m: Optional[float] = None,
        delta_l_m: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        samples_per_cycle: Optional[int] = None,
    ) -> SimulationResult: ...
