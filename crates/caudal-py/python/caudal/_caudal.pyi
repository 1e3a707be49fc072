from typing import List, Optional, Tuple

class InputError(ValueError): ...

class Robot:
    @staticmethod
    def load(path: str) -> Robot: ...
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
    ) -> Tuple[str, List[Tuple[str, List[float]]]]: ...
