import os
from typing import Any, Dict, List, Optional, Tuple, Union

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

class Robot:
    @classmethod
    def load(cls, path: Union[str, os.PathLike[str]]) -> Robot: ...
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
