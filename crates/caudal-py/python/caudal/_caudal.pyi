from typing import Any, Callable, Dict, List, Optional, Tuple

_Row = Tuple[int, List[float], List[float], float, Optional[str]]
_Columns = List[Tuple[str, List[float]]]

class InputError(ValueError): ...

class Simulator:
    def set(self, **commands: Any) -> None: ...
    def advance(self, dt: float) -> None: ...
    def reset(self) -> None: ...
    def state(self) -> Dict[str, Any]: ...
    time_s: float
    period_s: float
    joints: List[str]
    mass_kg: float
    body_length_m: float
    free_length_range_m: Optional[Tuple[float, float]]

class Study:
    @staticmethod
    def load(path: str) -> Study: ...
    path: str
    n_cases: int
    header: List[str]
    parameters: List[str]
    def run_cases(self, cases: List[int]) -> List[_Row]: ...
    def sweep(
        self,
        out: Optional[str] = ...,
        shard: Tuple[int, int] = ...,
        fresh: bool = ...,
        progress: Optional[Callable[[int, int], None]] = ...,
    ) -> Tuple[List[_Row], List[str]]: ...

class SweepFolder:
    @staticmethod
    def open(study: Study, out: str, fresh: bool = ...) -> SweepFolder: ...
    def todo(self, study: Study, shard: Tuple[int, int] = ...) -> List[int]: ...
    def done(self) -> int: ...
    def append(self, rows: List[_Row]) -> int: ...
    def finish(self, study: Study) -> Tuple[List[_Row], List[str]]: ...
    def close(self) -> None: ...

def optimize(path: str, out: Optional[str] = ...) -> str: ...
def identify(path: str, method: str = ..., out: Optional[str] = ...) -> Tuple[str, _Columns, _Columns, List[_Columns]]: ...
def analyze(path: str, **options: Any) -> str: ...

class Robot:
    @staticmethod
    def load(path: str) -> Robot: ...
    @staticmethod
    def bundled(name: str) -> Robot: ...
    def simulator(self, **options: Any) -> Simulator: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    def simulate(
        self,
        *,
        amplitude_deg: Optional[float] = ...,
        frequency_hz: Optional[float] = ...,
        phase_lag_deg: Optional[float] = ...,
        bias_deg: Optional[float] = ...,
        duration_s: Optional[float] = ...,
        current_m_s: Optional[float] = ...,
        thrust_test: bool = ...,
        servo_model: bool = ...,
        gait: Optional[str] = ...,
        mode: Optional[str] = ...,
        gamma_m: Optional[float] = ...,
        delta_l_m: Optional[float] = ...,
        rtol: Optional[float] = ...,
        atol: Optional[float] = ...,
        samples_per_cycle: Optional[int] = ...,
    ) -> Tuple[str, List[Tuple[str, Any]]]: ...
